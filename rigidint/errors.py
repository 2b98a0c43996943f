"""The one exception type users see: a message that names the parameter and what is allowed."""


class RigidintError(ValueError):
    """Bad input or an unsolvable request; the CLI prints it as one line and exits non-zero."""
