"""Ensembles: trained models of one family called on the same inputs, their answers combined
(the surface heads' ``SurfaceEnsemble``, the path models' ``PathEnsemble``). Their checkpoints
hold ``{"members": [config, ...]}`` as the config; ``models.averaging`` writes them."""

from __future__ import annotations

from torch import nn


class Ensemble(nn.Module):
    """Trained models of one family called on the same inputs, their answers combined by the
    subclass's ``forward``. A subclass names its member module (``MEMBER``), the config fields
    every member must have alike (``SHARED``: what decides the inputs it reads) and the family
    in messages (``WHAT``); its ``config`` is the first member's."""

    MEMBER: type[nn.Module]
    SHARED: tuple[str, ...] = ()
    WHAT = "models"

    def __init__(self, members: list):
        super().__init__()
        if len(members) < 2:
            raise ValueError(f"a mean of {self.WHAT} needs at least two members, not {len(members)}")
        for c in members[1:]:
            differ = [k for k in self.SHARED if getattr(c, k) != getattr(members[0], k)]
            if differ:
                raise ValueError(f"{self.WHAT} that read different inputs cannot be averaged: {differ} differ")
        self.members = nn.ModuleList(self.MEMBER(c) for c in members)

    @property
    def config(self):
        return self.members[0].config
