"""Control: saturation, the tracking law, trajectories, the safety layer (pure math)."""
