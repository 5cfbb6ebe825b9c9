"""Analysis of finished runs: seed-spacing quality, cell fill, damage, drive loads and wear (numpy only)."""
from workbench.analysis.loads import torque_power_stats, wear_summary
from workbench.analysis.regions import region_count, region_count_stats
from workbench.analysis.metering import (
    CV_LABEL, GBT_LABEL, ISO_LABEL, STALL_FACTOR, MeteringResult, RunningIndices, Stall, cell_fill_stats,
    cell_passage_times, damage_rate, metering_indices, theoretical_spacing, wilson_interval,
)

__all__ = [
    "CV_LABEL", "GBT_LABEL", "ISO_LABEL", "MeteringResult", "RunningIndices", "STALL_FACTOR", "Stall",
    "cell_fill_stats", "cell_passage_times", "damage_rate", "metering_indices", "region_count", "region_count_stats",
    "theoretical_spacing", "torque_power_stats", "wear_summary", "wilson_interval",
]
