import dataclasses

import pytest

from torchrr.rig import QuarterCarParams


def test_table_2_1_defaults():
    p = QuarterCarParams()
    assert (p.sprung_mass, p.unsprung_mass) == (70.0, 12.0)
    assert (p.spring_stiffness, p.tyre_stiffness) == (1.6e3, 80e3)
    assert (p.cubic_stiffness, p.damping) == (12.8e6, 500.0)
    assert not p.is_linear


def test_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        QuarterCarParams().sprung_mass = 1.0


def test_linear():
    p = QuarterCarParams(damping=250.0)
    lin = p.linear()
    assert lin.cubic_stiffness == 0.0 and lin.is_linear
    assert dataclasses.replace(lin, cubic_stiffness=p.cubic_stiffness) == p


@pytest.mark.parametrize("pct", [0.0, 2, 10.0, 20])
def test_mismatched_eqs_7_1_to_7_5(pct):
    p = QuarterCarParams()
    q = p.mismatched(pct)
    f = pct / 100
    assert q.sprung_mass == pytest.approx(70.0 * (1 - f))
    assert q.unsprung_mass == pytest.approx(12.0 * (1 + f))
    assert q.damping == pytest.approx(500.0 * (1 - f))
    assert q.spring_stiffness == pytest.approx(1.6e3 * (1 + f))
    assert q.tyre_stiffness == pytest.approx(80e3 * (1 - f))
    assert q.cubic_stiffness == p.cubic_stiffness


@pytest.mark.parametrize(
    "pct, match", [(-1, "percent must be >= 0"), (100, "percent must be < 100")]
)
def test_mismatched_bounds(pct, match):
    with pytest.raises(ValueError, match=match):
        QuarterCarParams().mismatched(pct)


@pytest.mark.parametrize(
    "field", ["sprung_mass", "unsprung_mass", "spring_stiffness", "tyre_stiffness"]
)
@pytest.mark.parametrize("value", [0.0, -1.0])
def test_positive_fields(field, value):
    with pytest.raises(ValueError, match=f"{field} must be > 0"):
        QuarterCarParams(**{field: value})


def test_damping_nonnegative_and_types():
    assert QuarterCarParams(damping=0).damping == 0.0
    with pytest.raises(ValueError, match="damping must be >= 0"):
        QuarterCarParams(damping=-1.0)
    with pytest.raises(TypeError, match="must be a real number"):
        QuarterCarParams(sprung_mass="70")
    with pytest.raises(ValueError, match="cubic_stiffness must be finite"):
        QuarterCarParams(cubic_stiffness=float("inf"))


def test_negative_cubic_warns():
    with pytest.warns(RuntimeWarning, match="diverge"):
        p = QuarterCarParams(cubic_stiffness=-1e6)
    assert p.cubic_stiffness == -1e6
