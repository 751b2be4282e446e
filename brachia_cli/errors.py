"""The one user-facing error type. The CLI prints it as one red line and exits with 2."""


class BrachiaError(Exception):
    """A problem the user can fix: bad input file, unknown name, missing device...

    The message must name the thing that is wrong (file, bar, field, plugin) and why.
    """


def read_yaml(path, what: str):
    """The parsed contents of the YAML file ``path``; a file that cannot be read or parsed
    is a :class:`BrachiaError` naming it, ``what`` saying what it should be ("robot file",
    "reward config", ...)."""
    from pathlib import Path

    import yaml

    path = Path(path)
    try:
        return yaml.safe_load(path.read_text())
    except OSError as exc:
        raise BrachiaError(f"{path}: cannot read {what}: {exc.strerror}") from exc
    except yaml.YAMLError as exc:
        raise BrachiaError(f"{path}: YAML syntax error: {exc}") from exc
