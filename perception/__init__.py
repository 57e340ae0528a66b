"""Perception: from camera frames to the task parameter, the trash's image position."""
from .coords import CROP_LEFT, CROP_SIZE, from_normalized, to_normalized

__all__ = ["CROP_LEFT", "CROP_SIZE", "from_normalized", "to_normalized"]
