"""V+ program text for the adjustment motion."""
