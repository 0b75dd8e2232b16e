"""The baselines the paper's method is measured against (``docs/baselines.md``).

Each behind the same seam as the paper's controllers: a pure step function
on the robot's own :class:`~robot_agent.interfaces.SensePacket` and radio,
over a frozen state dataclass, with only the priors its own paper assumes
(``robot_agent.interfaces.METHOD_PRIORS``).

Roles per method:

* ``caging`` (:mod:`.caging`): every robot runs :class:`.caging.CagingController`;
  leader, pusher and guider are only roster names.
* ``occlusion`` (:mod:`.occlusion`): every robot runs
  :class:`.occlusion.OcclusionController`; no radio at all.
* ``cyclic-shift`` (:mod:`.cyclic`): the predecessor keeps the three roles;
  its leader and guiders are :mod:`.cyclic`'s, its pusher the paper's own
  (the predecessor's pusher is the same: push while flanked).
"""

from __future__ import annotations

from typing import Any

from robot_agent.interfaces import Controller


def baseline_for(role: str, method: str) -> Controller[Any]:
    """The controller a robot of ``role`` runs under baseline ``method``."""
    if method == "caging":
        from robot_agent.controllers.baselines.caging import CagingController

        return CagingController()
    if method == "occlusion":
        from robot_agent.controllers.baselines.occlusion import OcclusionController

        return OcclusionController()
    if method == "cyclic-shift":
        from robot_agent.controllers.baselines import cyclic

        return cyclic.controller(role)
    raise ValueError(f"no baseline method {method!r} (baselines: caging, occlusion, cyclic-shift)")
