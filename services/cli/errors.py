"""How a command fails: a one-line reason on stderr and an exit status (2 for bad input)."""


class CommandError(Exception):
    def __init__(self, message: str, status: int = 2):
        super().__init__(" ".join(str(message).split()))
        self.status = status
