"""Throughput benchmarks (not part of the runtime package): ``python -m omni_gym.bench``."""
