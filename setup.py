"""Package discovery; the metadata is in pyproject.toml.

``configs/`` and ``models/`` stay top-level folders of the repository. A wheel carries them as
package data of ``agents`` (``agents/shipped_configs``, ``agents/shipped_models``), which
``agents.paths`` reads through ``importlib.resources``. Each of their subfolders is listed as
a namespace package so that the whole tree (``configs/agents``, ``configs/sweeps``, one folder
per model, ...) is shipped without naming it here.
"""

from setuptools import find_namespace_packages, find_packages, setup

#: Installed package -> repository folder.
SHIPPED = {"agents.shipped_configs": "configs", "agents.shipped_models": "models"}
DATA_PACKAGES = [
    f"{package}.{sub}" if sub else package
    for package, folder in SHIPPED.items()
    for sub in ["", *find_namespace_packages(where=folder)]
]

setup(
    packages=[*find_packages(include=["omni_gym*", "agents", "agents.*"]), *DATA_PACKAGES],
    package_dir=SHIPPED,
    package_data={
        "omni_gym": ["py.typed"],
        "omni_gym.benchmark": ["scenarios.yaml"],
        **{p: ["*"] for p in DATA_PACKAGES},
    },
)
