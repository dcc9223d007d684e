"""urts_sim_bridge."""
