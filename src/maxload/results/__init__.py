"""Result directories: summary.json, trajectory NPZ files, search checkpoints."""

from maxload.results.report import SavedResult, load_result

__all__ = ["SavedResult", "load_result"]
