"""Value checks shared by the typed settings (:mod:`ncgrasp.station.scenario`,
:mod:`ncgrasp.station.perception.config`): the planners' checks
(:mod:`ncgrasp.planning.checks`), one message format, the caller's error class."""
from __future__ import annotations

from ncgrasp.planning.checks import check_nonneg, check_positive

__all__ = ["check_positive", "check_nonneg"]
