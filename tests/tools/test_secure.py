"""``swarm secure``: the CA, the certificates, the router's rules and the configs Zenoh loads."""

from __future__ import annotations

import json
import stat
from pathlib import Path

import pytest
import zenoh
from cryptography import x509
from cryptography.x509.oid import NameOID
from swarm_tools.cli import main
from swarm_tools.secure import access_control, write_credentials

from robot_agent import keys

IDS = ["L", "P", "G1", "G2"]


def cn(path: Path) -> str:
    cert = x509.load_pem_x509_certificate(path.read_bytes())
    return str(cert.subject.get_attributes_for_oid(NameOID.COMMON_NAME)[0].value)


def test_one_certificate_per_process_signed_by_the_ca(tmp_path: Path) -> None:
    creds = write_credentials(tmp_path, "r1", IDS, observers=["recorder"], hosts=["10.0.0.5"])
    ca = x509.load_pem_x509_certificate((tmp_path / "ca.pem").read_bytes())
    for name in ["router", "world", *IDS, "recorder"]:
        cert = x509.load_pem_x509_certificate((tmp_path / f"{name}.pem").read_bytes())
        cert.verify_directly_issued_by(ca)
        assert cn(tmp_path / f"{name}.pem") == name
        assert stat.S_IMODE((tmp_path / f"{name}.key").stat().st_mode) == 0o600
    router = x509.load_pem_x509_certificate((tmp_path / "router.pem").read_bytes())
    sans = router.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    assert "router" in sans.get_values_for_type(x509.DNSName)
    assert {str(a) for a in sans.get_values_for_type(x509.IPAddress)} >= {"127.0.0.1", "10.0.0.5"}
    assert set(creds.client_configs) == {"world", *IDS, "recorder"}


def test_every_config_is_one_zenoh_loads(tmp_path: Path) -> None:
    creds = write_credentials(tmp_path, "r1", IDS, observers=["recorder"])
    for path in [creds.router_config, *creds.client_configs.values()]:
        zenoh.Config.from_file(str(path))  # unknown keys would raise here
    g3 = json.loads((tmp_path / "G1.json5").read_text())
    tls = g3["transport"]["link"]["tls"]
    assert tls["enable_mtls"] and tls["connect_certificate"].endswith("/G1.pem")
    assert g3["transport"]["link"]["protocols"] == ["tls"]


def test_a_robot_is_granted_its_own_keys_only() -> None:
    acl = access_control("r1", IDS, ["recorder"])
    assert acl["enabled"] and acl["default_permission"] == "deny"
    rules = {r["id"]: r for r in acl["rules"]}
    [policy] = [p for p in acl["policies"] if p["subjects"] == ["s-robot-G1"]]
    granted = {(r["flows"][0], m, k) for rid in policy["rules"] for r in [rules[rid]]
               for m in r["messages"] for k in r["key_exprs"]}
    mine = keys.robot_prefix("r1", "G1") + "/"
    world = {keys.world_end_key("r1"), keys.world_alive_key("r1")}  # the run's end, read-only
    for flow, message, key in granted:
        if key in world:
            assert message in ("declare_subscriber", "put", "delete", "liveliness_token",
                               "declare_liveliness_subscriber", "liveliness_query", "reply")
            assert (flow == "ingress") == (message in ("declare_subscriber",
                                                        "declare_liveliness_subscriber",
                                                        "liveliness_query"))
            continue
        if message in ("put", "delete") and flow == "ingress":
            assert key == keys.act_key("r1", "G1")
        elif message == "declare_subscriber" and flow == "egress":
            assert key == keys.all_acts("r1")  # told of the world's subscriber, no more
        elif message == "declare_queryable" and flow == "egress":
            assert key == keys.all_configs("r1")
        else:
            assert key.startswith(mine), (flow, message, key)
    [observer] = [p for p in acl["policies"] if p["subjects"] == ["s-observer-recorder"]]
    keys_seen = {k for rid in observer["rules"] for k in rules[rid]["key_exprs"]}
    assert keys_seen == set(keys.monitor_keys("r1"))


def test_swarm_run_secure_refuses_inproc_in_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "paper-one-obstacle", "--mode", "inproc", "--secure", "--no-record"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--secure" in err[0]


def test_swarm_secure_writes_a_directory(tmp_path: Path) -> None:
    assert main(["secure", "paper-one-obstacle", "--out", str(tmp_path / "s"),
                 "--observer", "foxglove"]) == 0
    assert (tmp_path / "s" / "router.json5").exists()
    assert (tmp_path / "s" / "G14.json5").exists() and (tmp_path / "s" / "foxglove.pem").exists()
