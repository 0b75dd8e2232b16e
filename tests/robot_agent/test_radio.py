"""State gossip: what :func:`radio.merge_gossip` keeps from what neighbours send."""

from __future__ import annotations

from robot_agent.controllers import radio
from robot_agent.interfaces import Message


def _gs(sender: str, *rows: object) -> Message:
    return Message(sender, {"kind": "gs", "t": list(rows)})


def test_the_freshest_entry_wins_a_tie_goes_to_the_one_just_heard_and_own_is_age_0() -> None:
    table = (("G1", 0, 1, 3, 0), ("G2", 0, 1, 2, 5), ("G3", 1, 2, 4, 1))
    inbox = [
        _gs("G4", ["G2", 2, 1, 7, 1], ["G3", 0, 1, 9, 4], ["G5", 3, 2, 1, 2]),
        _gs("G6", ["G5", 0, 2, 8, 2], ["G2", 1, 1, 6, 3]),
    ]
    out = radio.merge_gossip(table, inbox, ("G1", 1, 2, 5, 0), max_age=10)
    assert out == (
        ("G1", 1, 2, 5, 0),   # own, not aged
        ("G2", 2, 1, 7, 2),   # heard at 1 (+1 hop): fresher than 5 + 1 and than 3 + 1
        ("G3", 1, 2, 4, 2),   # kept, aged: 1 + 1 beats 4 + 1
        ("G5", 0, 2, 8, 3),   # both heard at 2 + 1: the later message wins
    )


def test_malformed_entries_are_skipped_and_numbers_are_made_ints() -> None:
    inbox = [
        Message("G4", {"kind": "order", "t": [["G7", 0, 1, 1, 0]]}),  # not gossip
        Message("G4", {"kind": "gs", "t": "G7"}),                      # not a list
        _gs("G4", ["G7", 0, 1, 1], ("G8", 0, 1, 1, 0), [7, 0, 1, 1, 0],   # wrong shapes
            ["G9", "x", 1, 1, 0], ["G10", 0, 1, 1, "y"],              # not numbers
            ["G11", True, 2.0, 3.9, 1.0]),                             # coerced
    ]
    out = radio.merge_gossip((), inbox, None, max_age=10)
    assert out == (("G11", 1, 2, 3, 2),)
    assert all(type(v) is int for v in out[0][1:])


def test_entries_older_than_keep_ages_are_dropped() -> None:
    table = (("G1", 0, 1, 1, 4 * 3 - 1), ("G2", 0, 1, 1, 4 * 3))
    assert radio.merge_gossip(table, [], None, max_age=3) == (("G1", 0, 1, 1, 12),)
