"""The firmware's reference behaviour in Python: slip detector, calibration and grip state machine.

Integer arithmetic that the C core (firmware/core) mirrors to the bit; the specification is
firmware/BEHAVIOUR.md. Used by the emulator, `gripsense slip analyze` and the scenario vectors.
"""

from gripsense.slip.calibration import DEFAULT_ADC_KNOTS, DEFAULT_FORCE_MN, FsrCalibration, adc_to_mn
from gripsense.slip.detector import SlipDetector, pearson_q15, reference_unit, window_determinant
from gripsense.slip.grip import DEFAULT_CONFIG, SAMPLE_RATE_HZ, Event, GripCore, Reply, SampleResult

__all__ = ["DEFAULT_ADC_KNOTS", "DEFAULT_CONFIG", "DEFAULT_FORCE_MN", "Event", "FsrCalibration",
           "GripCore", "Reply", "SAMPLE_RATE_HZ", "SampleResult", "SlipDetector", "adc_to_mn",
           "pearson_q15", "reference_unit", "window_determinant"]
