"""Runs the Python blocks of docs/python.md in order, in one namespace, in a given folder: the docs
test runs them in a scratch folder, scripts/python-doc-plots.sh in docs/img/python/."""

import os
import pathlib
import re
import sys


def blocks(markdown):
    """The ```python blocks of a Markdown file, in order."""
    return re.findall(r"```python\n(.*?)```", pathlib.Path(markdown).read_text(), flags=re.S)


def run(markdown, folder):
    """Executes every block of `markdown` with `folder` as the working directory."""
    namespace = {"__name__": "__main__"}
    here = os.getcwd()
    os.chdir(folder)
    try:
        for k, code in enumerate(blocks(markdown)):
            exec(compile(code, f"{markdown} (python block {k + 1})", "exec"), namespace)
    finally:
        os.chdir(here)


if __name__ == "__main__":
    run(sys.argv[1], sys.argv[2])
