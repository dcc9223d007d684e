"""urts_control."""
