"""A robot body for firmware tests: fixed proximity values, settable steps."""

from __future__ import annotations


class StubBody:
    def __init__(self) -> None:
        self.speeds = (0, 0)
        self.counts = (0, 0)
        self.values = [0, 1, 2, 3, 4000, 5, 6, 7]

    def prox(self) -> list[int]:
        return list(self.values)

    def steps(self) -> tuple[int, int]:
        return self.counts

    def set_speeds(self, left: int, right: int) -> None:
        self.speeds = (left, right)

    def set_steps(self, left: int, right: int) -> None:
        self.counts = (left, right)
