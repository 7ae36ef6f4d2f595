"""Calibration from dot views: detection of image files, the solver run, the expected model
error, the acceptance thresholds and the result file."""
