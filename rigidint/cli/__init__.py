"""The command line (``rigidint``): parse, call the library, print; entry point ``main.main``."""
