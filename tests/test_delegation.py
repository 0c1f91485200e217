"""Tests of omni_gym.delegation: read-only attributes read from a held object."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import omni_gym  # noqa: F401  (registers the ids)
from omni_gym.delegation import Delegated, ReadOut


class _Engine:
    power_kw = 90.0


class _Car:
    power_kw = Delegated[float]("engine", "The engine's power (kW).")
    power_w = Delegated[float]("engine", "The engine's power (kW), converted.", lambda v: v * 1e3)

    def __init__(self) -> None:
        self.engine = _Engine()


def test_reads_the_held_objects_attribute_of_the_same_name_converted() -> None:
    car = _Car()
    car.engine.power_kw = 75.0
    assert car.power_kw == 75.0
    assert _Car.power_kw.__doc__ == "The engine's power (kW)."
    car.engine.power_w = 2.0  # type: ignore[attr-defined]
    assert car.power_w == 2000.0


def test_assigning_raises_and_keeps_the_held_value() -> None:
    car = _Car()
    with pytest.raises(AttributeError, match=r"power_kw is read-only: it is engine\.power_kw"):
        car.power_kw = 1.0
    assert car.power_kw == 90.0
    assert "power_kw" not in vars(car)


@pytest.mark.parametrize("name", ["dt", "config", "true_robot", "physics_params"])
def test_an_envs_delegated_attributes_cannot_be_overwritten(name: str) -> None:
    env = gym.make("OmniTrack-v0")
    before = getattr(env.unwrapped, name)
    with pytest.raises(AttributeError, match=f"{name} is read-only"):
        setattr(env.unwrapped, name, 0.5)
    assert getattr(env.unwrapped, name) is before
    env.close()


class _Robot:
    pose = ReadOut[np.ndarray]("_pose", "The pose (a copy).")
    heading = ReadOut[float]("_pose", "The heading.", lambda pose: float(pose[2]))

    def __init__(self) -> None:
        self._pose = np.array([1.0, 2.0, 0.5])


def test_a_read_out_is_a_copy_the_caller_owns_or_the_function_of_the_attribute() -> None:
    robot = _Robot()
    pose = robot.pose
    pose[0] = 9.0
    assert robot.pose.tolist() == [1.0, 2.0, 0.5] and robot.heading == 0.5
    assert _Robot.pose.__doc__ == "The pose (a copy)."
    with pytest.raises(AttributeError, match=r"^pose is read-only$"):
        robot.pose = np.zeros(3)  # type: ignore[misc]
