"""Policies: what gives the DMPs their forcing terms each tick (base.py says the interface). The
oracle ones are here; the camera-driven ones (cnn.py, convrnn.py, remote.py) load torch or zmq and
are imported where they are made."""
from .base import Observation, Percept, Policy
from .oracle import DemoForcing, TeacherForcing, ZeroForcing

POLICIES = ("cnn", "convrnn", "teacher", "demo", "straight")
"""Every policy by the name the command line and the Stack know it by, the camera-driven ones first."""

__all__ = ["POLICIES", "DemoForcing", "Observation", "Percept", "Policy", "TeacherForcing", "ZeroForcing"]
