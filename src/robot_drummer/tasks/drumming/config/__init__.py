"""Robot-specific configurations of the drumming task (the G1 in ``g1/``)."""
