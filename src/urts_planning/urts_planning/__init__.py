"""urts_planning."""
