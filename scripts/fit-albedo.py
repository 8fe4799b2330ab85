#!/usr/bin/env python3
"""The albedo table of docs/fitting.md: for each material fitted by scripts/fit-tables.sh, the
largest relative error of its best fit's directional albedo against the data's over theta_o = 0
to 60 degrees, in luminance and in the worst RGB channel, from `lobes albedo --json` (200,000
importance samples per direction, phi_o = 0).

Usage: scripts/fit-albedo.py [DATA_DIR]   (after scripts/fit-tables.sh; LOBES names the binary,
default target/release/lobes). Prints the Markdown table."""

import json
import os
import pathlib
import subprocess
import sys

LUMINANCE = (0.2126, 0.7152, 0.0722)
MAX_THETA_O = 60.0
SAMPLES = "200000"


def albedo(lobes, material):
    """{theta_o: (r, g, b)} at phi_o = 0 for theta_o up to MAX_THETA_O."""
    out = subprocess.run(
        [lobes, "albedo", str(material), "--phi", "0", "--samples", SAMPLES, "--json"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return {row["theta_o"]: row["albedo"] for row in json.loads(out) if row["theta_o"] <= MAX_THETA_O}


def main():
    root = pathlib.Path(__file__).resolve().parent.parent
    data = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else root / "../shared/data/measured")
    lobes = os.environ.get("LOBES", str(root / "target/release/lobes"))
    tables = root / "out/fit-tables"
    print("| material | best model | loss | albedo error, luminance | worst channel |")
    print("| --- | --- | --- | --- | --- |")
    for f in sorted(data.glob("*.bsdf")):
        name = f.stem
        best = next(line for line in (tables / f"{name}.md").read_text().splitlines() if line.startswith("| 1 |"))
        cells = [c.strip() for c in best.split("|")]
        model, loss = cells[2], cells[3]
        fit, measured = albedo(lobes, tables / f"{name}-best.toml"), albedo(lobes, f)
        lum = lambda e: sum(w * c for w, c in zip(LUMINANCE, e))
        lum_err = max(abs(lum(fit[t]) / lum(measured[t]) - 1) for t in measured)
        worst = max(abs(a / b - 1) for t in measured for a, b in zip(fit[t], measured[t]))
        print(f"| {name} | {model} | {loss} | {100 * lum_err:.1f}% | {100 * worst:.1f}% |")


if __name__ == "__main__":
    main()
