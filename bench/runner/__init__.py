"""Running scenarios: one scenario's run, many on worker processes, the checks before a run,
the exit statuses, and the reference model's demo."""
