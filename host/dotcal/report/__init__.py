"""What a calibration is turned into for people and other tools: the HTML report with its plots,
and exports (OpenCV, ROS, mrcal, JSON)."""
