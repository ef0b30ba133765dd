"""Global localisation of the swinging end from camera images of the map's ArUco markers
(seed 000, §5.1: eq. 14, Algorithm 2).  See :mod:`.localizer` for the methods."""

from .corners import EdgeFit, refine_edges
from .localizer import METHODS, REFINES, Localizer, PoseRecord, default_detector_parameters, to_gray
from .sources import Frame, check_times, iter_frames, name_time, summarize, tum_line, tum_text

__all__ = [
    "Localizer", "PoseRecord", "METHODS", "REFINES", "default_detector_parameters", "to_gray",
    "EdgeFit", "refine_edges",
    "Frame", "iter_frames", "check_times", "name_time", "tum_line", "tum_text", "summarize",
]
