"""The examples of docs/python.md run and make their plots."""

import doc_examples
from conftest import MEASURED, REPO


def test_the_tutorial_runs(tmp_path, monkeypatch):
    monkeypatch.setenv("LOBES_MEASURED", str(MEASURED))
    doc = REPO / "docs" / "python.md"
    assert len(doc_examples.blocks(doc)) >= 6
    doc_examples.run(doc, tmp_path)
    for png in ["lobe-slices.png", "albedo.png", "sphere.png", "best-fits.png"]:
        assert (tmp_path / png).stat().st_size > 1000, png
