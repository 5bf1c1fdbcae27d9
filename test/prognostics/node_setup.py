"""Shared set-up of the node tests that resume a flown engine (fusion, snapshot topic).

- :func:`resumed_state_file`: the state file of an engine that has flown ``flights``
  RAK MAM flights (600 mg each, docs/design.md s.4), written for the node to resume;
  :func:`resumed_node_parameters`: the node's parameters that resume it (RAK, MAM, no
  stale warning) plus the test's own; :func:`start_resumed_node`: both, then the node
  started on them, up once its ``HPC efficiency`` status reports the test's key at 0;
- :func:`probe_fixture`: a ``probe`` fixture on a test module's nominal domain (a
  :class:`node_harness.Probe`, closed after the test).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from node_harness import NodeProcess, Probe  # noqa: E402

from hpcfoul_ros.core.chain.engine_flow import SurrogateMassFlow  # noqa: E402
from hpcfoul_ros.core.chain.environment import default_environments  # noqa: E402
from hpcfoul_ros.core.chain.flight_profile import default_flight_profile  # noqa: E402
from hpcfoul_ros.core.chain.parameters import default_engine  # noqa: E402
from hpcfoul_ros.core.streaming.state_store import save_state  # noqa: E402
from hpcfoul_ros.core.streaming.tracker import EngineTracker, TrackerConfig  # noqa: E402
from hpcfoul_ros.core.units import MG_PER_KG  # noqa: E402

RAK_MAM_DOSE_MG = 600.0  # docs/design.md s.4 RAK MAM dose 600 mg
EFF = 'fouling_node: HPC efficiency'


def resumed_state_file(tmp_path: Path, hardware_id: str, flights: int) -> Path:
    """``<hardware_id>.state.json`` in ``tmp_path``: ``flights`` RAK MAM flights flown."""
    e = default_engine()
    tr = EngineTracker(e, default_environments(), default_flight_profile(),
                       SurrogateMassFlow(e.mass_flow), TrackerConfig(airport='RAK',
                                                                     season='MAM'))
    for _ in range(flights):
        tr.model.advance(RAK_MAM_DOSE_MG / MG_PER_KG)
    p = tmp_path / f'{hardware_id}.state.json'
    save_state(p, hardware_id, tr.to_dict())
    return p


def resumed_node_parameters(state: Path, hardware_id: str, **extra: object,
                            ) -> dict[str, object]:
    """fouling_node parameters resuming ``state`` at RAK in MAM, with ``extra`` added."""
    return {'engine_id': hardware_id, 'state_file': str(state), 'airport': 'RAK',
            'season': 'MAM', 'stale_warn_s': 0.0, **extra}


def start_resumed_node(tmp_path: Path, probe: Probe, domain: int, hardware_id: str,
                       flights: int, up_key: str, **extra: object,
                       ) -> tuple[Path, dict[str, object], NodeProcess]:
    """State file, parameters and the node started on them, once ``up_key`` reads ``'0'``.

    Returns ``(state, params, node)``; the node is killed if it does not come up (the
    caller kills it otherwise).
    """
    state = resumed_state_file(tmp_path, hardware_id, flights)
    params = resumed_node_parameters(state, hardware_id, **extra)
    node = NodeProcess(tmp_path, domain, params, tag=hardware_id)
    try:
        probe.wait_for(lambda: probe.value(hardware_id, EFF, up_key) == '0', 60,
                       f'node up ({up_key} 0):\n{node.log()}' if not node.alive()
                       else f'node up ({up_key} 0)')
    except BaseException:
        node.kill()
        raise
    return state, params, node


def probe_fixture(domain: int):
    """A ``probe`` fixture for a test module: ``probe = probe_fixture(DOMAIN)``."""

    @pytest.fixture
    def probe():
        pr = Probe(domain)
        yield pr
        pr.close()

    return probe
