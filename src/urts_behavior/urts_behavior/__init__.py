"""urts_behavior."""
