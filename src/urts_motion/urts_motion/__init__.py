"""urts_motion."""
