"""The tactics' geometry: whom each sends where, by which lane. The rules that
decide which tactic applies, in their one priority order, are in
:mod:`robot_agent.controllers.leader.rules`."""
