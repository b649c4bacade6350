"""Player detection: the geometric detector (default, no weights) and the multimodal BEV network.

    from perception.detection import make_detector
    det = make_detector("geometric", rig, court)
    detections = det.step(frame)          # SensorFrame -> Detections (court frame)
"""

from perception.detection.config import BevConfig, DetectionConfig, GeometricConfig
from perception.detection.detector import DETECTORS, Detector, make_detector
from perception.detection.geometric import GeometricDetector, check_cloud

__all__ = ["make_detector", "Detector", "DETECTORS", "GeometricDetector", "check_cloud", "DetectionConfig",
           "GeometricConfig", "BevConfig"]
