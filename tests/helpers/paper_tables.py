"""The paper's table S2 typed in from its text, as an oracle independent of configs/domain/."""

from __future__ import annotations

# Table S2 of the paper, verbatim (robot type -> skill set).
TABLE_S2: dict[str, set[str]] = {
    "uheli": {"global_exploration"},
    "uav": {"local_exploration", "inspection", "monitoring", "detection", "throwing",
            "liquid_spray", "gas_spray", "ignition"},
    "ugv": {"local_exploration", "inspection", "monitoring", "transportation", "ignition",
            "solid_spray", "liquid_spray", "gas_spray"},
    "tugv": {"local_exploration", "inspection", "monitoring", "transportation", "ignition",
             "building", "solid_spray", "laying", "cleanup", "liquid_spray", "gas_spray"},
    "dog": {"local_exploration", "inspection", "monitoring", "operation", "building", "rescue",
            "cleanup", "ignition", "fixing"},
}
