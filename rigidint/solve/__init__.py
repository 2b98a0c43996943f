"""Solving: the event engine, its events, rigidity, assembly and the linear algebra."""
