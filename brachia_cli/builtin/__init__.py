"""brachia's built-in plugins: course generators, reward terms and
termination terms.

They live in the package but are registered through entry points in ``pyproject.toml``
exactly as a third-party package registers its own (groups ``brachia.courses``,
``brachia.rewards`` and ``brachia.terminations``): nothing finds them any other way.
"""
