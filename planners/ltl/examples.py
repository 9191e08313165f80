"""Example missions from the paper, written in our syntax.

`S1` is the chemical-plant emergency-response formula (Supplementary eq. S1), verbatim
up to notation: □ = G, ◇ = F, ∧ = &, ∨ = |, → = ->. `S1_TASKS` are the task atoms of
Fig. S2 (bold in Table S1); the other propositions are response actions.
"""

from __future__ import annotations

S1 = (
    "G F monitor"
    " & G("
    "((tp | poi) -> F(insp & F res))"
    " & ((tp | poi) U (res & monitor))"
    " & (af -> F(insp & F(cut | cool) & F ext))"
    " & (htlf -> (af U (insp & F(cover | cool) & F ext)))"
    " & (hvf -> (insp & F(cut & F ext)))"
    " & (h2s -> (insp & F(ignite | ads) & F monitor))"
    " & (tank -> (insp & F(cool & F(repair & monitor))))"
    ")"
)

S1_RESCUE_TASKS = frozenset({"tp", "poi"})
S1_HAZARD_TASKS = frozenset({"af", "htlf", "hvf", "h2s", "tank"})
S1_TASKS = S1_RESCUE_TASKS | S1_HAZARD_TASKS
