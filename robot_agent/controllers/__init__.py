"""The controllers of the three roles (Fig. 4 of the paper) behind one registry.

``controller_for(role)`` returns the :class:`~robot_agent.interfaces.Controller`
of ``leader``, ``pusher`` or ``guider``. Each is a pure step function over a
frozen state dataclass; see the role's module for its FSM.
"""

from __future__ import annotations

from typing import Any

from robot_agent.interfaces import Controller


def controller_for(role: str) -> Controller[Any]:
    """The controller for ``role`` (``leader``, ``pusher``, ``guider``)."""
    if role == "leader":
        from robot_agent.controllers.leader import LeaderController

        return LeaderController()
    if role == "pusher":
        from robot_agent.controllers.pusher import PusherController

        return PusherController()
    if role == "guider":
        from robot_agent.controllers.guider import GuiderController

        return GuiderController()
    raise ValueError(f"no controller for role {role!r} (roles: leader, pusher, guider)")
