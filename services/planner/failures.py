"""Why a plan failed: a reason code (liftnav.messages.REASON_CODES) and a sentence for a person."""


class PlanFailure(Exception):
    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason, self.message = reason, message
