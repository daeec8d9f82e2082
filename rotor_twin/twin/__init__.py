"""The live twin without ROS: settings, the fixed-step core, model cache and health monitoring."""
