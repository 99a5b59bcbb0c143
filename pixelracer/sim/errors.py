"""Errors raised by the simulator layer for bad data files and bad inputs."""


class DataFileError(ValueError):
    """A track, car or tyre data file is malformed.

    The message always names the file, the field and what is allowed.
    """

    def __init__(self, source: str, field: str, problem: str):
        self.source = source
        self.field = field
        self.problem = problem
        super().__init__(f"{source}: field '{field}': {problem}")


class UnknownNameError(KeyError):
    """A track, car, tyre or scenario name that is not shipped or registered."""

    def __init__(self, kind: str, name: str, allowed: list[str]):
        self.kind = kind
        self.name = name
        self.allowed = sorted(allowed)
        super().__init__(f"unknown {kind} '{name}'; allowed: {', '.join(self.allowed)}")

    def __str__(self) -> str:  # KeyError would quote the whole message
        return self.args[0]
