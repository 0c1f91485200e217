"""The robot model: wheel geometry and kinematics (no simulator, no gymnasium)."""
