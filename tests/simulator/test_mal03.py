"""MAL03, the seed's experiment: PID alone has not settled after 30 min; SV moves recover."""

import numpy as np
import pytest

from opsynth.simulator import simulate


@pytest.fixture(scope="module")
def pid_only():
    return simulate("mal03", {"magnitude": 1.2}, minutes=40)


def test_fi101_jumps_at_once_and_pcv101_closes(pid_only):
    f = pid_only.signals["FI101.PV"]
    assert f[0] == pytest.approx(50.1, abs=0.1)
    assert f[1] > 1.4 * 50.1  # the IEC valve equation gives x1.51 at a fixed opening
    mv = np.array(pid_only.signals["PC130.MV"])
    assert mv[0] == pytest.approx(50.0)
    assert (np.diff(mv[:31]) < 0).all()  # PC130 keeps closing PCV101
    assert mv[30] < 40.0


def test_pid_alone_has_not_settled_after_30_minutes(pid_only):
    pv = np.array(pid_only.signals["PC130.PV"])
    assert abs(pv[30] - 0.784) > 0.02
    assert sum(pid_only.reward.per_step[:30]) <= 5.0
    # the research note's prototype: peak ~0.849 MPaG near 22 min, 0.846 at 30 min
    assert pv.max() == pytest.approx(0.849, abs=0.003)
    assert 18 <= int(pv.argmax()) <= 26
    assert not pid_only.tripped


@pytest.mark.parametrize("gain", [10.0, 20.0, 30.0])
def test_a_proportional_set_point_rule_recovers(gain):
    def rule(t, readings):
        sv = 0.784 - gain * (readings["PC130.PV"] - 0.784)
        return {"PC130.SV": float(np.clip(sv, 0.50, 0.86))}

    result = simulate("mal03", {"magnitude": 1.2}, policy=rule)
    assert result.total_reward >= 15.0
    assert abs(result.signals["PC130.PV"][-1] - 0.784) < 0.005


def test_ramp_and_late_start_follow_the_parameters():
    r = simulate("mal03", {"magnitude": 1.1, "ramp_min": 20, "start_min": 10})
    assert r.history["t_min"][0] == -10.0
    assert len(r.history["t_min"]) == 10
    # 10 min into a 20 min ramp the supply is half way to 1.1 x 0.933
    assert r.signals["FEED.C2H4.P"][0] == pytest.approx(0.933 * 1.05, rel=1e-6)
    assert r.signals["FEED.C2H4.P"][10] == pytest.approx(0.933 * 1.1, rel=1e-6)


def test_supply_pressure_fall_lowers_the_pressure():
    r = simulate("mal03", {"magnitude": 0.9})
    assert r.signals["FI101.PV"][1] < 0.7 * 50.1
    assert min(r.signals["PC130.PV"]) < 0.784 - 0.02
