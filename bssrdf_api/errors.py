"""The one error type for bad input: a scene, a profile, a point, a file.

The CLI turns it into a one-line message and exit code 2; nothing else is
allowed to reach the user as a traceback for input the user wrote.
"""


class InputError(ValueError):
    """Bad user input. ``field`` names what is wrong (``object.radius``)."""

    def __init__(self, field: str, problem: str):
        self.field = field
        self.problem = problem
        super().__init__(f"{field}: {problem}")

    def __reduce__(self):  # pickles with its field (a report section built in another process)
        return type(self), (self.field, self.problem), self.__dict__
