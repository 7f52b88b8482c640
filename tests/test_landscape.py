"""experiments.studies.landscape: the grid axes, a tiny real map, its page; the CLI's flags."""

import json
import subprocess
import sys

import numpy as np
import pytest

from experiments.studies import landscape


def test_axis_is_log_only_for_a_box_spanning_decades_from_above_zero():
    ks, log = landscape.axis(10.0, 3000.0, 5)
    assert log and ks[0] == 10.0 and ks[-1] == pytest.approx(3000.0)
    np.testing.assert_allclose(np.diff(np.log(ks)), np.log(300.0) / 4)
    bs, log = landscape.axis(0.0, 30.0, 5)
    assert log and bs[0] == 0.0 and bs[1] == pytest.approx(0.1) and bs[-1] == pytest.approx(30.0)
    mid, log = landscape.axis(5.0, 30.0, 6)
    assert not log and mid.tolist() == [5.0, 10.0, 15.0, 20.0, 25.0, 30.0]


def test_tiny_map_of_the_paper_task(tmp_path):
    assert (
        landscape.main(
            ["--task", "paper", "--resolution", "3", "--i-values", "1", "--out", str(tmp_path)]
        )
        == 0
    )
    result = json.loads((tmp_path / "landscape_paper.json").read_text())
    f = np.array(result["f_obj"])
    assert f.shape == (3, 3) and np.all(np.isfinite(f))
    best = result["optimum"]
    assert best["f_obj"] == pytest.approx(f.min(), rel=1e-12)  # the marked optimum is the grid's
    assert result["local_minima"][0]["f_obj"] == pytest.approx(f.min(), rel=1e-12)
    assert (tmp_path / "landscape_paper.png").stat().st_size > 1000
    page = tmp_path / "page.md"
    assert landscape.main(["--markdown", str(page), "--out", str(tmp_path)]) == 0
    assert "| paper |" in page.read_text() and "on a bound" in page.read_text()


@pytest.mark.parametrize("args", [["--task", "nope"], ["--resolution", "2", "--task", "wide"], []])
def test_bad_flags_exit_2(args):
    out = subprocess.run(
        [sys.executable, "-m", "experiments.studies.landscape", *args],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 2 and "error" in out.stderr
