"""The benchmark: scenarios, metrics, evaluation and the classical policy."""
