"""Static walking: stance schedule, footholds, swing trajectories, touch-down detection."""
