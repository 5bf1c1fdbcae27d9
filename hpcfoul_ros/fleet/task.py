"""The per-bag work of a fleet replay, as a Dask worker runs it (docs/design.md s.10).

:func:`replay_bag_task` replays one bag of one engine from the state the previous
bag left, through the project's one replay driver (:func:`hpcfoul_ros.bag.bag_replay.replay_bag`,
the one ``hpcfoul replay`` and the node's bag mode use), and returns plain data: the new
tracker state and ``replay`` record, one row per flight (the driver's per-flight
results) and the summary. No physics and no replay loop live here. A bag the replay refuses
(:class:`HpcFoulError`) comes back as ``{'ok': False, 'error': ...}``: the caller
reports it for that engine and goes on.
"""

from __future__ import annotations

import math
import os
import time
from typing import Any

from ..core.errors import HpcFoulError
from ..core.model_setup import SETUP_KEYS, ModelSetup

__all__ = ['replay_bag_task', 'replay_bags_task', 'warm_up', 'worker_setup']

_SETUPS: dict[tuple, ModelSetup] = {}


def worker_setup(config: dict[str, Any]) -> ModelSetup:
    """``ModelSetup.load(**config)``, built once per worker process.

    ``config``: keyword arguments of :meth:`ModelSetup.load` (:data:`SETUP_KEYS`; a missing
    key = the shipped file).
    """
    unknown = sorted(set(config) - set(SETUP_KEYS))
    if unknown:
        raise HpcFoulError(f'fleet configuration: unknown key(s) {", ".join(unknown)}; '
                           f'valid: {", ".join(SETUP_KEYS)}')
    key = tuple((k, repr(config.get(k))) for k in SETUP_KEYS)
    setup = _SETUPS.get(key)
    if setup is None:
        setup = ModelSetup.load(**config)
        _SETUPS.clear()  # one configuration per run: keep one
        _SETUPS[key] = setup
    return setup


def warm_up(config: dict[str, Any]) -> int:
    """Load ``config`` and import the replay modules in this worker; return its pid.

    ``client.run(warm_up, config)`` before a timed run keeps start-up out of the clock.
    """
    from .. import bag  # noqa: F401 - imported for its start-up cost
    from ..bag import replay  # noqa: F401 - imported for its start-up cost

    worker_setup(config)
    return os.getpid()


def _rss_bytes() -> int:
    try:
        import psutil

        return int(psutil.Process().memory_info().rss)
    except Exception:  # noqa: BLE001 - RSS is a report, never a failure
        return 0


def _finite(value: float) -> float | None:
    return None if math.isnan(value) else float(value)


def _return_dose_mg(tracker: Any) -> float | None:
    try:
        return float(tracker.return_flight_dose_mg())
    except HpcFoulError:
        return None  # no season yet


def replay_bag_task(config: dict[str, Any], bag: str, airport: str | None,
                    state: dict[str, Any] | None, replay: dict[str, Any] | None,
                    ) -> dict[str, Any]:
    """Replay ``bag`` from ``state``; return the new state, the flights and the summary.

    Parameters
    ----------
    config : dict
        Keyword arguments of :meth:`ModelSetup.load` (paths or None for the shipped files).
    bag : str
        rosbag2 directory or ``.mcap`` file, readable on the worker.
    airport : str or None
        Airport while no ``airport`` sample is held (``hpcfoul replay --airport``).
    state, replay : dict or None
        Tracker state and ``replay`` record left by the engine's previous bag.

    Returns
    -------
    dict
        ``ok``; when true: ``state``, ``replay``, ``flights`` (``cycle``, ``dose_mg``
        [mg], ``touchdown_ns`` [ns], ``eta_hpc`` [-], ``delta_eta`` [-],
        ``egt_margin_loss_K`` [K], ``fuel_burn_increase_pct`` [%], ``d_overall``
        [-], ``airport``, ``season``), ``summary`` (``cycles``, ``eta_hpc``,
        ``delta_eta``, ``d_overall``, ``rejected_samples``, ``gaps``, ``samples``,
        ``skipped_samples``, ``flights_to_wash``), ``seconds`` [s], ``cpu_seconds``
        [s] (this process), ``rss_bytes``,
        ``pid``; when false: ``error``.
    """
    from ..bag import DEFAULT_TOPIC_MAP
    from ..bag.bag_replay import replay_bag
    from ..core.streaming.tracker import TrackerConfig

    t0 = time.perf_counter()
    c0 = time.process_time()
    try:
        setup = worker_setup(config)
        config_kw: dict[str, Any] = {'season': 'auto'}
        if airport:
            config_kw['airport'] = airport
        run = replay_bag(bag, setup, TrackerConfig(**config_kw),
                         {k: k for k in DEFAULT_TOPIC_MAP}, state, replay)
        tracker = run.tracker
        flights = [f.as_dict() for f in run.outcome.flights]
        res = tracker.result()
        summary = {'cycles': int(tracker.model.state.cycles), 'eta_hpc': float(res.eta_hpc),
                   'delta_eta': float(res.delta_eta),
                   **{k: float(v) for k, v in setup.operators_units(res.delta_eta).items()},
                   'd_overall': float(res.d_overall),
                   'rejected_samples': int(tracker.rejected_samples), 'gaps': int(tracker.gaps),
                   'samples': int(tracker.samples),
                   'skipped_samples': int(run.skipped_samples),
                   'flights_to_wash': _finite(tracker.cycles_to_threshold()),
                   'return_flight_dose_mg': _return_dose_mg(tracker)}
        out = {'ok': True, 'state': tracker.to_dict(), 'replay': run.record,
               'flights': flights, 'summary': summary}
    except HpcFoulError as err:
        out = {'ok': False, 'error': str(err)}
    out.update(seconds=time.perf_counter() - t0, cpu_seconds=time.process_time() - c0,
               rss_bytes=_rss_bytes(), pid=os.getpid())
    return out


def replay_bags_task(config: dict[str, Any], bags: list[tuple[str, str | None]],
                     state: dict[str, Any] | None, replay: dict[str, Any] | None,
                     fusion: dict[str, Any] | None = None) -> dict[str, Any]:
    """:func:`replay_bag_task` for consecutive bags of one engine, in order.

    A bag that fails leaves the state as it was for the next one. ``fusion``: None, or
    ``prognostics`` (the estimate so far, or None) and ``measurements`` (``[cycle,
    delta_eta, sigma]`` rows) to keep the engine's live estimate
    (:class:`hpcfoul_ros.fleet.engine_estimate.EngineFusion`). Returns ``bags`` (one result per
    bag, without its ``state``), ``state``/``replay``/``summary`` after the last bag that
    succeeded (None if none did), with ``fusion``: ``prognostics`` and ``prognosis``
    (None if no bag succeeded), ``rejected_measurements``, ``fusion_error``; and
    ``seconds``, ``cpu_seconds`` (the worker process: its Dask threads too),
    ``thread_cpu_seconds`` (this task's thread), ``rss_bytes``, ``pid``.
    """
    t0 = time.perf_counter()
    c0 = time.process_time()
    h0 = time.thread_time()
    results = []
    summary = None
    fus = fusion_error = None
    if fusion is not None:
        from .engine_estimate import EngineFusion
        try:
            fus = EngineFusion(worker_setup(config).engine, fusion.get('prognostics'), state,
                               fusion.get('measurements') or [])
        except HpcFoulError as err:
            fusion_error = f'prognostics: {err}'
    for path, airport in bags:
        res = replay_bag_task(config, path, airport, state, replay)
        if res['ok']:
            state, replay, summary = res.pop('state'), res['replay'], res['summary']
            if fus is not None:
                fus.flights(res['flights'])
        results.append(res)
    out = {'bags': results, 'state': state if summary is not None else None,
           'replay': replay if summary is not None else None, 'summary': summary}
    if fusion is not None:
        out.update(prognostics=None, prognosis=None, fusion_error=fusion_error,
                   rejected_measurements=fus.rejected if fus is not None else [])
        future = summary and summary.get('return_flight_dose_mg')
        if fus is not None and future is not None:
            out['prognostics'], out['prognosis'] = fus.result(future)
    out.update(seconds=time.perf_counter() - t0, cpu_seconds=time.process_time() - c0,
               thread_cpu_seconds=time.thread_time() - h0, rss_bytes=_rss_bytes(),
               pid=os.getpid())
    return out
