"""Input and output: the particle reader and the run's output writers."""
