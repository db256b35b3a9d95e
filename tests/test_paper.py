"""The paper's experiments (§V-A): verdicts, Experiment 2's closest approach, counts, CLI."""

from __future__ import annotations

import numpy as np
import pytest

from dvc_pin.camera import PinholeCamera
from dvc_pin.cli import main
from dvc_pin.paper import PAPER_JOINT_SIGN, paper_experiments
from dvc_pin.visibility import VisibilityChecker


@pytest.fixture(scope="module")
def checkers(irb6600):
    cam = PinholeCamera.paper()
    return {b: VisibilityChecker(irb6600, cam, bound=b) for b in ("paper", "tight")}


def test_the_experiments_as_data():
    exps = paper_experiments()
    assert [e.name for e in exps] == ["Experiment 1", "Experiment 2", "Experiment 3"]
    assert [e.paper_visible for e in exps] == [True, True, False]
    assert [e.paper_evaluations for e in exps] == [353, 3583, 86]
    assert np.allclose(exps[0].target, [3.0, 0.0, 1.5])
    assert np.allclose(exps[1].target, [3.0, 0.0, 1.2])
    for e in exps:
        assert np.allclose(e.q_end, e.table_q_end * PAPER_JOINT_SIGN)
        assert e.q_end[5] == -e.table_q_end[5] and e.q_end[:5].tolist() == e.table_q_end[:5].tolist()
        with pytest.raises(ValueError):
            e.q_start[0] = 1.0  # read-only


def test_joint_6_negation_is_documented_once_in_the_module():
    import dvc_pin.paper as paper

    assert "Joint 6 is negated" in paper.__doc__


@pytest.mark.parametrize("bound", ["paper", "tight"])
def test_verdicts_match_the_paper(checkers, bound):
    for e in paper_experiments():
        r = checkers[bound].check(e.q_start, e.q_end, e.target)
        assert r.visible == e.paper_visible, (e.name, r.reason)
    e3 = paper_experiments()[2]
    r3 = checkers[bound].check(e3.q_start, e3.q_end, e3.target)
    assert r3.reason == "left the view"  # leaves mid-way: both endpoints are in view
    assert checkers[bound].is_visible(e3.q_start, e3.target)
    assert checkers[bound].is_visible(e3.q_end, e3.target)


def test_experiment_2_closest_approach(checkers):
    e2 = paper_experiments()[1]
    traj = checkers["tight"].image_trajectory(e2.q_start, e2.q_end, e2.target, n=4001)
    assert traj[:, 0].min() == pytest.approx(-319.5, abs=0.1)
    assert (traj[:, 0] > -320).all()


def test_the_table_values_literally_lose_the_target(checkers):
    # Without the joint-6 negation the final configuration puts the target below the
    # image (y_i ≈ 251 px): the paper's outcomes need the negation.
    e1 = paper_experiments()[0]
    y_i = checkers["tight"].image_point(e1.table_q_end, e1.target)[1]
    assert y_i == pytest.approx(251, abs=2)
    assert not checkers["tight"].is_visible(e1.table_q_end, e1.target)


def test_paper_bound_needs_no_more_evaluations_than_the_paper(checkers):
    for e in paper_experiments():
        rp = checkers["paper"].check(e.q_start, e.q_end, e.target)
        rt = checkers["tight"].check(e.q_start, e.q_end, e.target)
        assert rp.evaluations <= e.paper_evaluations, e.name
        assert rt.evaluations <= rp.evaluations, e.name
        assert rt.kinematics_calls <= rt.evaluations + 2


def test_cli_paper_prints_the_table_and_writes_figures(tmp_path, capsys):
    out = tmp_path / "figs"
    assert main(["paper", "--out", str(out), "--repeat", "1"]) == 0
    text = capsys.readouterr().out
    for word in ("Experiment 1", "Experiment 3", "353", "3583", "86", "leaves", "-319.5", str(out)):
        assert word in text
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert pngs == sorted(f"experiment_{k}_{kind}.png" for k in (1, 2, 3)
                          for kind in ("image", "bisection"))
    for p in out.glob("*.png"):
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_paper_without_figures(tmp_path, capsys):
    assert main(["paper", "--out", str(tmp_path / "none"), "--no-figures", "--repeat", "1"]) == 0
    assert not (tmp_path / "none").exists()
    assert "Experiment 2" in capsys.readouterr().out
