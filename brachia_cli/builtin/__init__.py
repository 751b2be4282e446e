"""brachia's built-in plugins: course generators and reward terms.

They live in the package but are registered through entry points in ``pyproject.toml``
exactly as a third-party package registers its own (groups ``brachia.courses`` and
``brachia.rewards``): nothing finds them any other way.
"""
