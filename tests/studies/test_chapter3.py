"""Chapter 3 studies (gaitopt.studies.chapter3): the effective roll-over shape of Tables 3.1-3.2."""

import math

import pytest

from gaitopt.periodic.orbit import solve
from gaitopt.studies import chapter3


def _lengths(r_h, r_f, stretch=1.0):
    foot = chapter3.rollover(r_f, r_h, midfoot=True)
    foot.update(hindfoot_length=stretch * math.sqrt(chapter3.LONG_SHAPE_RISE * r_h),
                forefoot_length=stretch * math.sqrt(chapter3.LONG_SHAPE_RISE * r_f))
    gait = solve(chapter3.base_problem().with_foot(foot))
    assert gait.converged, gait.reason
    step = gait.steps[0]
    return step.forefoot_length_used, step.hindfoot_length_used, step.phases


@pytest.mark.parametrize("r_h, r_f", [(0.5, 0.33), (0.5, 1.13), (0.01, 0.5)])
def test_the_effective_shape_ignores_the_excess_length(r_h, r_f):
    """Section 3.4.3.7: on a shape longer than the walker uses, the lengths used do not
    depend on how long the shape is (20 % longer: the same gait to solver accuracy)."""
    fore, hind, phases = _lengths(r_h, r_f)
    assert "heel" not in phases and "toe" not in phases
    fore2, hind2, _ = _lengths(r_h, r_f, stretch=1.2)
    assert fore2 == pytest.approx(fore, abs=1e-9) and hind2 == pytest.approx(hind, abs=1e-9)


def test_table_trends_are_the_thesis():
    """Tables 3.1-3.2: the forefoot length used grows with r_f, the hindfoot length with r_h."""
    fore = [_lengths(0.5, r_f)[0] for r_f in (0.33, 0.73, 1.13)]
    hind = [_lengths(r_h, 0.5)[1] for r_h in (0.01, 0.33, 0.65)]
    assert fore[0] < fore[1] < fore[2] and hind[0] < hind[1] < hind[2]


def test_report_only_in_a_folder_without_tables_is_refused(tmp_path, capsys):
    """Not a REPORT.md that says 'not computed' everywhere."""
    from gaitopt.cli import main

    assert main(["figures-ch3", "--report-only", "--out", str(tmp_path)]) == 2
    assert "no tables of figures-ch3 to report from" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
