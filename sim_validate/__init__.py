"""sim_validate: exact closed-loop simulation under asynchronous sampling."""
