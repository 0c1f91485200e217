"""Ray for the programs: connecting (embedded or a cluster) and an executor of Ray tasks.

Ray is imported only inside these functions, so that ``import omni_gym`` and the programs that
do not use it never import it (a test checks this); it comes with ``pip install
'omni_gym[sweep]'``.

Where Ray runs:

- embedded (the default): :func:`init_ray` starts Ray on this machine with ``cpus`` CPUs;
- a cluster: ``address`` (``--address``, e.g. ``ray://head:10001`` or ``head:6379``), or the
  ``RAY_ADDRESS`` environment variable, connects to a running one. Its nodes must have the
  project installed (``pip install 'omni_gym[sweep]'``), since tasks import it there.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from typing import Any

#: The backends of :func:`task_pool`.
BACKENDS = ("local", "ray")


def import_ray() -> Any:
    """``import ray``, or a clear error naming the extra to install.

    Raises:
        RuntimeError: If Ray is not installed.
    """
    try:
        import ray
    except ImportError:
        raise RuntimeError(
            "this needs Ray, which is not installed: pip install 'omni_gym[sweep]' "
            "(or pip install 'ray[tune]')"
        ) from None
    return ray


def cluster_address(address: str | None) -> str | None:
    """``address``, else ``RAY_ADDRESS`` from the environment, else None (embedded Ray)."""
    return address or os.environ.get("RAY_ADDRESS") or None


def init_ray(
    address: str | None = None, cpus: int | None = None, env_vars: Mapping[str, str] | None = None
) -> Any:
    """Connect to Ray: the cluster at ``address`` (or ``RAY_ADDRESS``), else embedded.

    An already initialized Ray (a test's session, a caller's) is used as it is.

    Args:
        address: A running cluster's address; None: ``RAY_ADDRESS``, else embedded Ray.
        cpus: CPUs of embedded Ray (None: all of this machine's); refused with a cluster,
            whose nodes say what they have.
        env_vars: Environment variables of the workers (a runtime environment).

    Returns:
        The ``ray`` module.

    Raises:
        ValueError: If both a cluster and ``cpus`` are given.
    """
    ray = import_ray()
    if ray.is_initialized():
        return ray
    where = cluster_address(address)
    kwargs: dict[str, Any] = {"include_dashboard": False, "logging_level": "warning"}
    if env_vars:
        kwargs["runtime_env"] = {"env_vars": dict(env_vars)}
    if where is not None:
        if cpus is not None:
            raise ValueError(
                f"--cpus applies to embedded Ray only; the cluster at {where!r} has its own CPUs"
            )
        ray.init(address=where, **kwargs)
    else:
        ray.init(address="local", num_cpus=cpus, **kwargs)
    return ray


class RayExecutor(Executor):
    """A ``concurrent.futures.Executor`` whose jobs are Ray tasks of one CPU each.

    The futures are those of the tasks' object refs, so ``as_completed`` and ``result()`` work
    as with a process pool; the functions and their arguments must be importable / picklable
    on the workers, as with ``ProcessPoolExecutor``.
    """

    def __init__(self, address: str | None = None, cpus: int | None = None) -> None:
        self.ray = init_ray(address, cpus)
        self.remotes: dict[Callable[..., Any], Any] = {}

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        """Run ``fn(*args, **kwargs)`` as a Ray task; its future."""
        if fn not in self.remotes:
            self.remotes[fn] = self.ray.remote(num_cpus=1)(fn)
        ref = self.remotes[fn].remote(*args, **kwargs)
        return ref.future()  # type: ignore[no-any-return]


def task_pool(backend: str, jobs: int, address: str | None = None) -> Executor:
    """The executor of a program's parallel jobs.

    Args:
        backend: ``local`` (``jobs`` spawned worker processes on this machine) or ``ray``
            (Ray tasks: embedded Ray with ``jobs`` CPUs, or the cluster at ``address`` /
            ``RAY_ADDRESS``).
        jobs: Worker processes, or the CPUs of embedded Ray.
        address: A Ray cluster (``ray`` only).

    Raises:
        ValueError: On an unknown backend, or an address with the local backend.
    """
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; valid: {', '.join(BACKENDS)}")
    if backend == "ray":
        return RayExecutor(address, None if cluster_address(address) else jobs)
    if address is not None:
        raise ValueError("--address needs --backend ray")
    import multiprocessing

    return ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn"))


__all__ = [
    "BACKENDS",
    "RayExecutor",
    "cluster_address",
    "import_ray",
    "init_ray",
    "task_pool",
]
