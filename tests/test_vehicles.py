"""Vehicle parameters: presets against Tables 1 and 2, derived geometry, validation."""

import math

import numpy as np
import pytest

from rover_gym.physics import vehicles
from rover_gym.physics.vehicles import LRV, MER, VehicleParams


def test_presets_match_tables_1_and_2():
    # Table 1 and Table 2 of the paper, as docs/model.md lists them.
    assert (MER.mass, MER.gravity, MER.axle_x, MER.track) == (
        180,
        3.77,
        (0.6, -0.1, -0.8),
        (1.9,) * 3,
    )
    assert (MER.mu_y_max, MER.cornering_stiffness, MER.aligning_m0, MER.aligning_c1) == (
        0.6,
        1100,
        1.1,
        20,
    )
    assert (LRV.mass, LRV.gravity, LRV.axle_x, LRV.track) == (660, 1.62, (1.2, -1.1), (1.8,) * 2)
    assert (LRV.mu_y_max, LRV.cornering_stiffness, LRV.aligning_m0, LRV.aligning_c1) == (
        0.6,
        5000,
        2,
        20,
    )
    # the paper states the wheelbases l = 1.4 m and 2.3 m
    assert MER.wheelbase == pytest.approx(1.4) and LRV.wheelbase == pytest.approx(2.3)
    assert (MER.n_axles, MER.n_wheels, LRV.n_axles, LRV.n_wheels) == (3, 6, 2, 4)


def test_yaw_inertia_is_the_documented_box():
    # uniform plate of wheelbase by track: m (l^2 + t^2) / 12, computed by hand
    assert MER.yaw_inertia == pytest.approx(180 * (1.4**2 + 1.9**2) / 12)
    assert LRV.yaw_inertia == pytest.approx(660 * (2.3**2 + 1.8**2) / 12)


def test_wheel_order_and_positions():
    # the documented order [11, 12, 21, 22, ...], left (y = +t/2) before right
    np.testing.assert_array_equal(MER.wheel_x, [0.6, 0.6, -0.1, -0.1, -0.8, -0.8])
    np.testing.assert_array_equal(MER.wheel_y, [0.95, -0.95] * 3)
    with pytest.raises(ValueError):
        MER.wheel_x[0] = 1.0  # read-only


def test_wheel_loads_equal_and_static():
    np.testing.assert_allclose(MER.wheel_loads(), np.full(6, 180 * 3.77 / 6))
    slope = math.radians(15)
    assert MER.wheel_loads(slope).sum() == pytest.approx(180 * 3.77 * math.cos(slope))
    static = LRV.replace(load_distribution="static")
    loads = static.wheel_loads()
    # two-axle statics: front axle m g b / l, rear m g a / l
    assert loads[0] + loads[1] == pytest.approx(660 * 1.62 * 1.1 / 2.3)
    assert loads[2] + loads[3] == pytest.approx(660 * 1.62 * 1.2 / 2.3)
    # moment balance about G
    assert (loads * LRV.wheel_x).sum() == pytest.approx(0.0, abs=1e-9)
    with pytest.raises(ValueError, match="slope"):
        MER.wheel_loads(math.pi / 2)


def test_get_by_name():
    assert vehicles.get("mer") is MER and vehicles.get("LRV") is LRV
    assert vehicles.get(MER) is MER
    with pytest.raises(ValueError, match="unknown vehicle"):
        vehicles.get("rover9")


@pytest.mark.parametrize(
    "change, field",
    [
        ({"mass": 0.0}, "mass"),
        ({"mass": -1.0}, "mass"),
        ({"gravity": float("nan")}, "gravity"),
        ({"yaw_inertia": 0.0}, "yaw_inertia"),
        ({"axle_x": (0.5,), "track": (1.0,)}, "axle_x"),
        ({"axle_x": (-0.8, -0.1, 0.6)}, "axle_x"),
        ({"axle_x": (0.6, 0.6, -0.8)}, "axle_x"),
        ({"axle_x": (0.6, float("nan"), -0.8)}, "axle_x"),
        ({"track": (1.9, 1.9)}, "track"),
        ({"track": (1.9, -1.9, 1.9)}, "track"),
        ({"cornering_stiffness": float("inf")}, "cornering_stiffness"),
        ({"mu_y_max": 0.0}, "mu_y_max"),
        ({"aligning_m0": -1.0}, "aligning_m0"),
        ({"load_distribution": "magic"}, "load_distribution"),
        ({"load_distribution": "static"}, "load_distribution"),  # three axles
        ({"mass": "heavy"}, "mass"),
    ],
)
def test_validation_names_the_field(change, field):
    with pytest.raises(ValueError, match=field):
        MER.replace(**change)


def test_n_axle_rover():
    rover = VehicleParams(
        mass=300.0,
        gravity=3.71,
        axle_x=(1.0, 0.3, -0.3, -1.0),
        track=(1.5,) * 4,
        yaw_inertia=vehicles.box_yaw_inertia(300.0, 2.0, 1.5),
        mu_y_max=0.5,
        mu_x_max=0.5,
        cornering_stiffness=2000.0,
        aligning_m0=1.0,
        aligning_c1=20.0,
    )
    assert rover.n_wheels == 8 and rover.a == 1.0 and rover.b == 1.0
    assert rover.wheel_loads().sum() == pytest.approx(300 * 3.71)
    assert rover.to_dict()["axle_x"] == (1.0, 0.3, -0.3, -1.0)
