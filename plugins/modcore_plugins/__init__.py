"""modcore's built-in plugins, each a module registered through the ``modcore`` entry points
exactly as a third-party plugin would be."""
