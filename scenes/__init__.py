"""The packaged scene gallery (TOML files, with the particle files they name).

``rigidint.scenes()`` lists them; ``rigidint.load_scene(name)`` reads one by name.
"""
