"""urts_bringup."""
