"""One batch of candidates through the closing: the stage between a planner's proposal and the metric.

:func:`close_batch` screens the batch's open pre-shapes against the resting planes
(:class:`ncgrasp.planning.grasp.support.SupportFilter`), closes the hand on what is left
(:func:`ncgrasp.planning.grasp.kinematic_closing.close_fingers`), keeps the closings with one
contact per finger, and screens their closing sweeps.  Every refused candidate is counted in
the run's :class:`ncgrasp.planning.grasp.plan_records.PlanResult`.
"""
from __future__ import annotations

import numpy as np

from ncgrasp.planning.grasp.kinematic_closing import ClosingStatus, close_fingers
from ncgrasp.planning.grasp.plan_records import CandidateBatch, PlanResult

__all__ = ["close_batch"]


def close_batch(sampler, batch: CandidateBatch, result: PlanResult) -> list:
    """Close the hand on every admissible candidate of ``batch`` and keep those with
    one contact per finger; counts the others in ``result``.

    Returns
    -------
    list of (b, ClosingResult, contacts) — b the candidate's index in the batch
    """
    p = sampler.params
    n_b = len(batch.X_OH)
    penetrating = np.zeros(n_b, dtype=bool) if batch.rejected is None else np.asarray(batch.rejected)
    unplaced = np.zeros(n_b, dtype=bool) if batch.no_placement is None else np.asarray(batch.no_placement)
    kept = np.flatnonzero(~penetrating & ~unplaced)
    result.n_no_placement += int(np.count_nonzero(unplaced & ~penetrating))
    planes = None
    if sampler.support is not None and len(kept):   # resting planes the open hand clears
        planes, cleared = sampler.support.screen_batch_preshapes(batch.X_OH, batch.q_open, kept,
                                                              result.n_support_batches)
        result.n_support_batches += 1
        result.n_support_refused += len(kept) - len(cleared)
        kept = cleared
    closed = [None] * n_b
    if len(kept):
        for b, r in zip(kept, close_fingers(sampler.hand, sampler.obj, batch.X_OH[kept], batch.q_open[kept],
                                            batch.close, p.closing,
                                            skip_clearance_finger=batch.skip_clearance_finger,
                                            required_fingers=batch.close)):
            closed[b] = r
    result.n_candidates += n_b if batch.group is None else int(batch.group[-1]) // batch.groups_per_point + 1
    result.n_configurations += len(kept) if batch.group is not None else 0
    valid = []
    for b, r in enumerate(closed):
        if unplaced[b] and not penetrating[b]:   # counted in n_no_placement, not closed
            continue
        if planes is not None and r is None and not penetrating[b]:   # counted in n_support_refused
            continue
        if r is None or r.status is ClosingStatus.OPEN_HAND_PENETRATES:
            result.n_open_penetrating += 1
            continue
        if r.status is ClosingStatus.MISSING_FINGER:
            result.n_not_three_fingers += 1
            continue
        contacts = sampler._finger_contacts(r.contacts, batch.fixed[b])
        if contacts is None:
            result.n_not_three_fingers += 1
            continue
        valid.append((b, r, contacts))
    if planes is not None and valid:
        rows = np.array([b for b, _, _ in valid])
        clear = sampler.support.screen_closings(planes[rows], batch.X_OH[rows], batch.q_open[rows],
                                             np.array([r.q for _, r, _ in valid]))
        result.n_support_refused += int(np.count_nonzero(~clear))
        valid = [v for v, c in zip(valid, clear) if c]
    return valid
