"""Which files the package carries (the rest of its metadata is in pyproject.toml).

The one step pyproject.toml cannot say: the wheel carries the repository's top-level urdf/ (the one
robot description) as the folder lwr_control/urdf/, where lwr_control.robot.urdf_dir looks first.
Beside it the teacher (lwr_control/data/) and the shipped weights (perception/data/).
"""
from setuptools import find_namespace_packages, setup

setup(packages=find_namespace_packages(include=["lwr_control*", "perception*", "dmp*", "safety*"]) + ["lwr_control.urdf"],
      package_dir={"lwr_control.urdf": "urdf"},
      package_data={"lwr_control": ["data/*.npz"], "perception": ["data/*.npz"], "lwr_control.urdf": ["*.urdf"]})
