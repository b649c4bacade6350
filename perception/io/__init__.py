"""Readers and writers for sensor files and datasets.

Point clouds: ``read_pcd`` / ``write_pcd`` (PCD ascii, binary, binary_compressed), ``read_ply`` /
``write_ply``, ``read_points`` (by suffix); Livox ``read_lvx`` / ``write_lvx``; images and video
(``read_image``, ``write_image``, ``VideoReader``, ``write_video``); rig files (``read_rig``,
``write_rig``); datasets: ``open_dataset`` (our sequence format or the paper's BasketBall layout) and
``SequenceWriter``. Bad files raise ``SensorFileError`` / ``TruncatedFileError`` / ``CalibrationError``
naming the file and the reason.
"""

from perception.io.basketball import BasketballDataset, CourtTransform, estimate_court_transform
from perception.io.cloud import PointCloud, read_points, write_points
from perception.io.dataset import Dataset, detect_format, open_dataset
from perception.io.images import VideoReader, read_image, write_image, write_video
from perception.io.lvx import LvxDevice, LvxFile, LvxFrame, read_lvx, write_lvx
from perception.io.pcd import read_pcd, read_pcd_header, write_pcd
from perception.io.ply import read_ply, write_ply
from perception.io.rigfile import read_rig, rig_from_dict, rig_to_dict, write_rig
from perception.io.sequence import SequenceDataset, SequenceWriter

__all__ = [
    "BasketballDataset", "CourtTransform", "estimate_court_transform", "PointCloud", "read_points",
    "write_points", "Dataset", "detect_format", "open_dataset", "VideoReader", "read_image", "write_image",
    "write_video", "LvxDevice", "LvxFile", "LvxFrame", "read_lvx", "write_lvx", "read_pcd", "read_pcd_header",
    "write_pcd", "read_ply", "write_ply", "read_rig", "rig_from_dict", "rig_to_dict", "write_rig",
    "SequenceDataset", "SequenceWriter",
]
