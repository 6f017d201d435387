"""The searches of §4.2 and §5.3: maximum payload (Fig. 1) and minimum time."""

from maxload.search.payload import (
    MinTimeResult,
    PayloadResult,
    Probe,
    diagnose,
    max_payload,
    min_time,
)

__all__ = ["MinTimeResult", "PayloadResult", "Probe", "diagnose", "max_payload", "min_time"]
