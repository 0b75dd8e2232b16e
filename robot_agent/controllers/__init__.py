"""The controllers behind one registry: the paper's three roles (Fig. 4) and the baselines.

``controller_for(role, method)`` returns the
:class:`~robot_agent.interfaces.Controller` a robot of ``role`` (``leader``,
``pusher``, ``guider``) runs in a run of ``method``
(:data:`~robot_agent.interfaces.METHODS`). Each is a pure step function over
a frozen state dataclass; see the role's module for its FSM, and
:mod:`robot_agent.controllers.baselines` for the other methods, and for which
of them keep the roles:

* ``eoh2022`` (the paper): leader, pusher and guider controllers;
* ``cyclic-shift`` (the predecessor): its own leader and guider, the paper's pusher;
* ``caging`` and ``occlusion``: one controller for every robot (roles collapse:
  every robot runs the same program, as those papers' robots do).
"""

from __future__ import annotations

from typing import Any

from robot_agent.interfaces import DEFAULT_METHOD, METHODS, Controller


def controller_for(role: str, method: str = DEFAULT_METHOD) -> Controller[Any]:
    """The controller for ``role`` (``leader``, ``pusher``, ``guider``) under ``method``."""
    if role not in ("leader", "pusher", "guider"):
        raise ValueError(f"no controller for role {role!r} (roles: leader, pusher, guider)")
    if method == "eoh2022":
        return _paper(role)
    if method in METHODS:
        from robot_agent.controllers.baselines import baseline_for

        return baseline_for(role, method)
    raise ValueError(f"no method {method!r} (methods: {', '.join(METHODS)})")


def _paper(role: str) -> Controller[Any]:
    if role == "leader":
        from robot_agent.controllers.leader import LeaderController

        return LeaderController()
    if role == "pusher":
        from robot_agent.controllers.pusher import PusherController

        return PusherController()
    from robot_agent.controllers.guider import GuiderController

    return GuiderController()
