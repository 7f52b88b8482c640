"""experiments.studies.realistic_features: every row is a valid real-arm scenario; its flags."""

import subprocess
import sys

from envs import get_task
from experiments.studies import realistic_features


def test_every_row_builds_a_scenario_with_one_change():
    wide = get_task("wide").scenario
    for label, fields in realistic_features.ROWS:
        scenario = wide.replace(**fields)
        arm = {"encoder_counts", "velocity_filter_hz", "actuation_delay", "torque_limit"}
        arm |= {"payload", "torque_noise"}
        assert scenario.measured_arm == bool(arm & set(fields)), label


def test_bad_gains_flag_exits_2():
    out = subprocess.run(
        [sys.executable, "-m", "experiments.studies.realistic_features", "--gains", "1"],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 2 and "--gains" in out.stderr
