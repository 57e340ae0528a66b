"""Policies: what gives the DMPs their forcing terms each tick (base.py says the interface). The
oracle ones are here; the camera-driven ones (cnn.py, convrnn.py, remote.py) load torch or zmq and
are imported where they are made."""
from .base import Observation, Percept, Policy
from .oracle import DemoForcing, TeacherForcing, ZeroForcing

__all__ = ["DemoForcing", "Observation", "Percept", "Policy", "TeacherForcing", "ZeroForcing"]
