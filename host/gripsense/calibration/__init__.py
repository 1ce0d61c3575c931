"""Calibration: hand-eye (camera on the flange), FSR force tables, and the servo's pulse-to-jaw-gap model."""
