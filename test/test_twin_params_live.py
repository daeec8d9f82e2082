"""Issue 8: a live parameter change is refused with the same message as a bad start-up value.

Kept apart from ``test_hardening_params.py`` and named to run after ``test_replay_node.py``: a
parameter client in this process (here and in ``test_twin_node.py``) disturbs the replay tests'
peers that come after it in the same session (seen under load; not investigated further).
"""
import pytest
from ros_util import Peer, fresh_domain_id, wait_until
from twin_util import start_entry, stop

from rotor_twin.config import ConfigError
from rotor_twin.twin.settings import validate


def test_a_live_change_gets_the_same_message_as_a_bad_start_up_value(tmp_path):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    domain = fresh_domain_id()
    twin = start_entry("twin_node", domain, {"cache_dir": str(tmp_path / "cache")}, log_path=tmp_path / "twin.log")
    try:
        with Peer(domain) as peer:
            client = AsyncParameterClient(peer.node, "/twin_node")
            assert client.wait_for_services(timeout_sec=60.0)
            for name, value in (("alarm.hysteresis", 5.0), ("predict.horizon_s", float("nan")),
                                ("alarm.error_force_n", [10.0])):
                fut = client.set_parameters([Parameter(name, value=value)])
                wait_until(fut.done, 20.0, f"set {name}")
                res = fut.result().results[0]
                with pytest.raises(ConfigError) as exc:
                    validate({name: value})
                assert not res.successful and res.reason == str(exc.value), (res.reason, str(exc.value))
    finally:
        assert stop(twin) == 0, (tmp_path / "twin.log").read_text()
