"""experiments.studies.wide_weight: one batch scored at every weight; its flags."""

import subprocess
import sys

from experiments.studies import wide_weight


def test_tiny_grid_table_has_a_row_per_weight(tmp_path, capsys):
    out = tmp_path / "w.md"
    assert wide_weight.main(["--resolution", "3", "--out", str(out)]) == 0
    rows = [line for line in out.read_text().splitlines() if line.startswith("| ") and "mm" in line]
    assert len(rows) == len(wide_weight.WEIGHTS)
    assert rows[0].startswith("| 1 |") and rows[-1].startswith("| 1e+06 |")


def test_bad_resolution_exits_2():
    out = subprocess.run(
        [sys.executable, "-m", "experiments.studies.wide_weight", "--resolution", "2"],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 2 and "--resolution" in out.stderr
