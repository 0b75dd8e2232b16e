"""The leader robot (Fig. 4, Table I, Algorithm 4), as a package of parts:

* :mod:`.state`: its state, the travellers, the typed picks;
* :mod:`robot_agent.controllers.formation`: sides, slots and rows (shared
  with the scenario loader);
* :mod:`.health`: dead, unheard and re-adopted guiders; arrivals;
* :mod:`.radio_graph`: who hears whom by the model (bridges, hanging rows);
* :mod:`.guards`: side, map and pusher guards;
* :mod:`.lanes`: lanes round the formation and their clearance checks;
* :mod:`.tactics`: whom each tactic sends where;
* :mod:`.rules`: the tactics' one priority order;
* :mod:`.orders`: E1L/E2L, wall orders, the cyclic shift, lining-up;
* :mod:`.path`: the global path and driving along it;
* :mod:`.tick` and :mod:`.controller`: one tick's context and the step.

``docs/leader.md`` describes each tactic and the test that pins it."""

from robot_agent.controllers.formation import slot_map
from robot_agent.controllers.leader.controller import LeaderController
from robot_agent.controllers.leader.guards import side_guards
from robot_agent.controllers.leader.state import MOVE, STOP_S, LeaderState, Pick, Traveller

__all__ = ["MOVE", "STOP_S", "LeaderController", "LeaderState", "Pick", "Traveller",
           "side_guards", "slot_map"]
