"""The formation's geometry (:mod:`robot_agent.controllers.formation`): one
Side convention, eq. (8)'s slots, the prepared formation the loader places."""

from __future__ import annotations

import math

from robot_agent.controllers import formation as f
from robot_agent.controllers.formation import SIDES, Side
from world_server.scenario import load_scenario


def test_side_is_the_row_number_with_its_index_sign_style_and_other() -> None:
    assert SIDES == (Side.RIGHT, Side.LEFT) and [int(s) for s in SIDES] == [1, 2]
    assert [s.index for s in SIDES] == [0, 1]
    assert [s.sign for s in SIDES] == [-1.0, 1.0] == [f.row_sign(1), f.row_sign(2)]
    assert [s.style for s in SIDES] == [1, -1]
    assert Side.RIGHT.other is Side.LEFT and Side.LEFT.other is Side.RIGHT
    assert all(Side.of_index(s.index) is s and Side.of_style(s.style) is s for s in SIDES)


def test_a_slot_is_2r_plus_eps_beside_the_leader_on_its_side() -> None:
    x, y = f.slot_map(1.0, 1.0, 0.0, Side.RIGHT, 0.25)
    assert math.isclose(x, 1.0) and math.isclose(y, 0.75)
    x, y = f.slot_map(1.0, 1.0, math.pi / 2, Side.LEFT, 0.25)
    assert math.isclose(x, 0.75) and math.isclose(y, 1.0, abs_tol=1e-12)
    along, lateral, pt = f.frame(1.0, 1.0, math.pi / 2)
    assert math.isclose(lateral((0.75, 1.0)), 0.25) and math.isclose(along((1.0, 2.0)), 1.0)
    assert all(math.isclose(a, b) for a, b in zip(pt(1.0, 0.25), (0.75, 2.0), strict=True))


def test_the_loader_places_the_prepared_formation_with_the_same_functions() -> None:
    s = load_scenario("paper-no-obstacle")
    r, eps = s.robot.radius, s.robot.margin
    lead = next(rb for rb in s.robots if rb.id == "L")
    for rb in s.robots:
        if rb.role != "guider":
            continue
        head = f.slot_map(lead.x, lead.y, lead.theta, rb.row, f.head_offset(r, eps))
        assert (rb.x, rb.y) == f.rank_back(head, lead.theta, rb.rank, s.row_spacing())
    radii = [o.radius for o in s.objects]
    behind = f.chain_offsets(radii, r, eps)
    for o, d in zip(s.objects, behind, strict=True):
        assert math.isclose(math.hypot(o.x - lead.x, o.y - lead.y), d)
    # the leader's stop offset: the mean of the same offsets (summed its own way)
    assert math.isclose(f.chain_stop_offset(radii, r, eps), sum(behind) / len(behind))
