"""brachia's built-in plugins.

They are registered through entry points in ``pyproject.toml`` exactly as a third-party
package registers its own (group ``brachia.courses`` for course generators).
"""
