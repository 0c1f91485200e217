"""omni_gym: a Gymnasium benchmark for omni-directional robots under wheel-speed saturation.

Implements the prioritized tracking controller of Indiveri, Paulus and Plöger, "Task Based
Kinematical Robot Control in the Presence of Actuator Velocity Saturation and Its Application to
Trajectory Tracking for an Omni-wheeled Mobile Robot"; equation numbers in docstrings refer to it.

``import omni_gym`` registers ``OmniTrack-v0``, ``OmniTrackSafe-v0`` and
``OmniTrackResidual-v0`` with Gymnasium; it imports neither stable-baselines3 nor torch.
"""

from omni_gym.envs.registration import ENV_IDS, register_envs
from omni_gym.model.robot import OmniRobot

__version__ = "0.1.0"

register_envs()

__all__ = ["ENV_IDS", "OmniRobot", "__version__", "register_envs"]
