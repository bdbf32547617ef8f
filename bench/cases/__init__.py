"""Runners: they own the time loop, the controller and the seeds, and drive any engine."""
