"""``swarm secure SCENARIO --out DIR``: credentials and access rules for one run.

    swarm secure paper-one-obstacle --out secure/ --host 10.0.0.5
    swarm router --zenoh-config secure/router.json5
    world-server paper-one-obstacle --zenoh-config secure/world.json5
    robot-agent --run paper-one-obstacle --id G3 --zenoh-config secure/G3.json5

Writes a certificate authority (``ca.pem``; its key ``ca.key`` stays with
whoever issues credentials, never on a robot), one certificate and key per
process, named in the certificate's common name (``router``, ``world``, each
robot's id, each observer's name), the router's Zenoh config (``router.json5``:
mutual TLS, TLS only, and an ``access_control`` block) and one client config
per process (``<name>.json5``). The bus enforces the rules, in the router:

* robot X may subscribe to its own ``sense``, ``config`` (a query) and
  ``fault`` keys and publish its own ``act``, ``alive`` (a liveliness token)
  and ``stats`` (a queryable), and hear its world's end (``world/end``, and
  the liveliness token ``world/alive``);
* the world may do anything under ``swarm/<run>/``: it publishes every
  ``sense``, subscribes to every ``act``, answers every ``config``;
* an observer (``--observer recorder``) may only subscribe to the monitoring
  keys (``state``, ``event``, ``status``);
* everything else is denied, and a client without a certificate of this
  authority cannot even connect.

Certificates come from the ``cryptography`` package, TLS and the rules from
Zenoh's own router (``transport/link/tls``, ``access_control``): nothing here
encrypts or filters a message itself.
"""

from __future__ import annotations

import argparse
import datetime
import ipaddress
import json
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from robot_agent import keys
from world_server.scenario import ScenarioError, load_scenario

#: Common names of the two non-robot processes (robot ids are L, P, G1...).
ROUTER, WORLD = "router", "world"
#: Names the router's certificate holds by default: loopback, and the Compose
#: service names of the router and the world (either may run the router).
DEFAULT_HOSTS = ("localhost", "127.0.0.1", "router", "world")
#: Certificates last a year: long enough for a lab's campaign, short enough
#: that a lost robot's key does not stay good for ever.
VALID_DAYS = 365
DEFAULT_PORT = 7447


@dataclass(frozen=True, slots=True)
class Credentials:
    """Where ``write_credentials`` put things (paths as written into the configs)."""

    out: Path
    router_config: Path
    client_configs: dict[str, Path]
    """Per process name (``world``, robot ids, observers)."""


def register(sub: Any) -> None:
    p = sub.add_parser("secure", help="write credentials and access rules for a run",
                       description=__doc__.split("\n\n")[0])
    p.add_argument("scenario", help="a built-in scenario name or a path")
    p.add_argument("--out", required=True, metavar="DIR", help="directory to write")
    p.add_argument("--run", dest="run_name", help="run name (default: the scenario's name)")
    p.add_argument("--host", action="append", default=[], metavar="NAME_OR_IP",
                   help="another name or address of the router's host, for its certificate "
                        f"(always: {', '.join(DEFAULT_HOSTS)})")
    p.add_argument("--router", metavar="HOST:PORT", default=f"router:{DEFAULT_PORT}",
                   help=f"where clients connect (default router:{DEFAULT_PORT})")
    p.add_argument("--listen", metavar="ENDPOINT", default=f"tls/0.0.0.0:{DEFAULT_PORT}",
                   help=f"where the router listens (default tls/0.0.0.0:{DEFAULT_PORT})")
    p.add_argument("--observer", action="append", default=[], metavar="NAME",
                   help="a monitor's name (e.g. recorder, foxglove): subscribe-only credentials")
    p.add_argument("--cert-dir", metavar="PATH",
                   help="the directory the configs name for the PEM files (default: --out, "
                        "absolute; /run/secrets for Compose)")
    p.set_defaults(func=cmd_secure)


def cmd_secure(args: argparse.Namespace) -> int:
    try:
        scenario = load_scenario(args.scenario)
    except ScenarioError as exc:
        print(f"swarm secure: {exc}", file=sys.stderr)
        return 2
    try:
        creds = write_credentials(
            Path(args.out), args.run_name or scenario.name, list(scenario.robot_ids()),
            observers=args.observer, hosts=args.host, router=args.router, listen=args.listen,
            cert_dir=args.cert_dir,
        )
    except (ValueError, OSError) as exc:
        print(f"swarm secure: {exc}", file=sys.stderr)
        return 2
    print(f"swarm secure: wrote a CA, {len(creds.client_configs) + 1} certificates and their "
          f"Zenoh configs to {creds.out}", file=sys.stderr)
    return 0


# ---------------------------------------------------------------------------
# Certificates


def _name(cn: str) -> Any:
    from cryptography import x509
    from cryptography.x509.oid import NameOID

    return x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, cn)])


def _new_key() -> Any:
    from cryptography.hazmat.primitives.asymmetric import ec

    return ec.generate_private_key(ec.SECP256R1())


def _pem_key(key: Any) -> bytes:
    from cryptography.hazmat.primitives import serialization

    return key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                             serialization.NoEncryption())


def _pem_cert(cert: Any) -> bytes:
    from cryptography.hazmat.primitives import serialization

    return cert.public_bytes(serialization.Encoding.PEM)  # type: ignore[no-any-return]


def make_ca(name: str = "swarm-transport CA") -> tuple[Any, Any]:
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes

    key = _new_key()
    now = datetime.datetime.now(datetime.UTC)
    cert = (
        x509.CertificateBuilder()
        .subject_name(_name(name)).issuer_name(_name(name))
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(minutes=5))
        .not_valid_after(now + datetime.timedelta(days=VALID_DAYS))
        .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        .add_extension(x509.KeyUsage(
            digital_signature=True, key_cert_sign=True, crl_sign=True,
            content_commitment=False, key_encipherment=False, data_encipherment=False,
            key_agreement=False, encipher_only=False, decipher_only=False), critical=True)
        .sign(key, hashes.SHA256())
    )
    return key, cert


def issue(ca_key: Any, ca_cert: Any, cn: str, hosts: Sequence[str] = ()) -> tuple[Any, Any]:
    """A key and a certificate for ``cn``, for TLS client and server use;
    ``hosts`` become its subject alternative names (DNS names or IP addresses)."""
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes
    from cryptography.x509.oid import ExtendedKeyUsageOID

    key = _new_key()
    now = datetime.datetime.now(datetime.UTC)
    sans: list[x509.GeneralName] = []
    for h in dict.fromkeys([cn, *hosts]):
        try:
            sans.append(x509.IPAddress(ipaddress.ip_address(h)))
        except ValueError:
            sans.append(x509.DNSName(h))
    cert = (
        x509.CertificateBuilder()
        .subject_name(_name(cn)).issuer_name(ca_cert.subject)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(minutes=5))
        .not_valid_after(now + datetime.timedelta(days=VALID_DAYS))
        .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
        .add_extension(x509.SubjectAlternativeName(sans), critical=False)
        .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH,
                                              ExtendedKeyUsageOID.CLIENT_AUTH]), critical=False)
        .sign(ca_key, hashes.SHA256())
    )
    return key, cert


# ---------------------------------------------------------------------------
# Access rules

#: Zenoh's message kinds a subscriber, a publisher and so on need, per flow
#: as the router sees it (ingress: from that client; egress: towards it).
_SUBSCRIBE = (("ingress", ("declare_subscriber",)), ("egress", ("put", "delete")))
_PUBLISH = (("ingress", ("put", "delete")),)
_QUERY = (("ingress", ("query",)), ("egress", ("reply",)))
_QUERYABLE = (("ingress", ("declare_queryable", "reply")), ("egress", ("query",)))
_TOKEN = (("ingress", ("liveliness_token",)),)
#: Watching a liveliness token: told of it (and of its end), and asking who holds it.
_WATCH = (("ingress", ("declare_liveliness_subscriber", "liveliness_query")),
          ("egress", ("liveliness_token", "reply")))
#: The router tells a publisher's session which subscribers match (so that it
#: sends only what someone reads) and a querier's which queryables: the world's
#: are on wildcard keys, so a robot must be told of those wildcard declarations.
_SEE_SUBSCRIBER = (("egress", ("declare_subscriber",)),)
_SEE_QUERYABLE = (("egress", ("declare_queryable",)),)


def _rules(rule_id: str, grants: Sequence[tuple[Sequence[tuple[str, Sequence[str]]], str]]
           ) -> list[dict[str, Any]]:
    out = []
    for n, (what, key) in enumerate(grants):
        for flow, messages in what:
            out.append({"id": f"{rule_id}-{n}-{flow}", "permission": "allow", "flows": [flow],
                        "messages": list(messages), "key_exprs": [key]})
    return out


def access_control(run: str, robot_ids: Sequence[str], observers: Sequence[str] = ()
                   ) -> dict[str, Any]:
    """The router's ``access_control`` block: each subject's own keys, nothing else."""
    rules: list[dict[str, Any]] = []
    subjects: list[dict[str, Any]] = []
    policies: list[dict[str, Any]] = []

    def grant(subject: str, cn: str, grants: Any) -> None:
        mine = _rules(f"r-{subject}", grants)
        rules.extend(mine)
        subjects.append({"id": f"s-{subject}", "cert_common_names": [cn]})
        policies.append({"id": f"p-{subject}", "rules": [r["id"] for r in mine],
                         "subjects": [f"s-{subject}"]})

    everything = ("put", "delete", "declare_subscriber", "query", "declare_queryable", "reply",
                  "liveliness_token", "liveliness_query", "declare_liveliness_subscriber")
    grant(WORLD, WORLD, [((("ingress", everything), ("egress", everything)),
                          f"{keys.run_prefix(run)}/**")])
    for rid in robot_ids:
        grant(f"robot-{rid}", rid, [
            (_SUBSCRIBE, keys.sense_key(run, rid)),
            (_SUBSCRIBE, keys.fault_key(run, rid)),
            (_QUERY, keys.config_key(run, rid)),
            (_PUBLISH, keys.act_key(run, rid)),
            (_TOKEN, keys.alive_key(run, rid)),
            (_QUERYABLE, keys.stats_key(run, rid)),
            (_SUBSCRIBE, keys.world_end_key(run)),
            (_WATCH, keys.world_alive_key(run)),
            (_SEE_SUBSCRIBER, keys.all_acts(run)),
            (_SEE_QUERYABLE, keys.all_configs(run)),
        ])
    for name in observers:
        grant(f"observer-{name}", name, [(_SUBSCRIBE, k) for k in keys.monitor_keys(run)])
    return {"enabled": True, "default_permission": "deny", "rules": rules,
            "subjects": subjects, "policies": policies}


# ---------------------------------------------------------------------------
# Zenoh configs


def _tls(cert_dir: str, name: str, side: str) -> dict[str, Any]:
    return {
        "root_ca_certificate": f"{cert_dir}/ca.pem",
        f"{side}_private_key": f"{cert_dir}/{name}.key",
        f"{side}_certificate": f"{cert_dir}/{name}.pem",
        "enable_mtls": True,
    }


def router_config(cert_dir: str, listen: str, acl: dict[str, Any]) -> dict[str, Any]:
    return {
        "mode": "router",
        "listen": {"endpoints": [listen]},
        "scouting": {"multicast": {"enabled": False}},
        "transport": {"link": {"protocols": ["tls"], "tls": _tls(cert_dir, ROUTER, "listen")}},
        "access_control": acl,
    }


def client_config(cert_dir: str, name: str, router: str) -> dict[str, Any]:
    return {
        "mode": "client",
        "connect": {"endpoints": [f"tls/{router}"]},
        "scouting": {"multicast": {"enabled": False}},
        "transport": {"link": {"protocols": ["tls"], "tls": _tls(cert_dir, name, "connect")}},
    }


def _write(path: Path, data: bytes, private: bool = False) -> None:
    path.write_bytes(data)
    if private:
        os.chmod(path, 0o600)


def write_credentials(
    out: Path, run: str, robot_ids: Sequence[str], *, observers: Sequence[str] = (),
    hosts: Sequence[str] = (), router: str = f"router:{DEFAULT_PORT}",
    listen: str = f"tls/0.0.0.0:{DEFAULT_PORT}", cert_dir: str | None = None,
) -> Credentials:
    """Write the CA, every process's certificate and key, and the Zenoh configs."""
    keys.run_prefix(run)  # refuses a run name no key expression can hold
    names = [WORLD, *robot_ids, *observers]
    if len(set(names)) != len(names) or ROUTER in names:
        raise ValueError(f"process names must be distinct and not {ROUTER!r}: {names}")
    out.mkdir(parents=True, exist_ok=True)
    where = cert_dir or str(out.resolve())
    ca_key, ca_cert = make_ca()
    _write(out / "ca.pem", _pem_cert(ca_cert))
    _write(out / "ca.key", _pem_key(ca_key), private=True)
    key, cert = issue(ca_key, ca_cert, ROUTER, [*DEFAULT_HOSTS, *hosts])
    _write(out / f"{ROUTER}.pem", _pem_cert(cert))
    _write(out / f"{ROUTER}.key", _pem_key(key), private=True)
    acl = access_control(run, robot_ids, observers)
    router_path = out / f"{ROUTER}.json5"
    router_path.write_text(json.dumps(router_config(where, listen, acl), indent=1) + "\n")
    clients: dict[str, Path] = {}
    for name in names:
        key, cert = issue(ca_key, ca_cert, name)
        _write(out / f"{name}.pem", _pem_cert(cert))
        _write(out / f"{name}.key", _pem_key(key), private=True)
        path = out / f"{name}.json5"
        path.write_text(json.dumps(client_config(where, name, router), indent=1) + "\n")
        clients[name] = path
    return Credentials(out=out, router_config=router_path, client_configs=clients)


# ---------------------------------------------------------------------------
# `swarm run --secure`


def check_run_args(args: argparse.Namespace) -> None:
    """Refuse ``swarm run --secure`` combinations that have no secured bus to run over."""
    if not getattr(args, "secure", False):
        if getattr(args, "credentials", None):
            raise ScenarioError("--credentials", args.credentials, "only with --secure")
        return
    if args.mode == "inproc":
        raise ScenarioError("--secure", "--mode", "inproc runs use no bus; use --mode processes")
    if args.connect or args.zenoh_config:
        raise ScenarioError(
            "--secure", "--connect/--zenoh-config",
            "--secure makes its own router and credentials; with your own router, run "
            "`swarm secure` and give each process its config (deploy/README.md)")


def local_run(run: str, robot_ids: Sequence[str], listen: str | None, port: int,
              credentials: str | None = None
              ) -> tuple[Path | None, str, Path, dict[str, str]]:
    """Credentials for one ``swarm run --secure`` on this host: those ``swarm secure``
    wrote to ``credentials``, or fresh ones in a new private directory (returned
    first, for the caller to delete; ``None`` for given ones). Returns
    ``(that directory, listen endpoint, router config, {robot id: client config})``."""
    import tempfile

    host_port = (listen or f"tls/127.0.0.1:{port}").split("/", 1)[-1]
    host, _, p = host_port.rpartition(":")
    connect = f"{'127.0.0.1' if host in ('0.0.0.0', '') else host}:{p}"
    if credentials is not None:
        given = Path(credentials)
        missing = [n for n in (ROUTER, *robot_ids) if not (given / f"{n}.json5").exists()]
        if missing:
            raise ScenarioError("--credentials", credentials,
                                f"no config for {', '.join(missing)}; run `swarm secure` "
                                "for this scenario there")
        return (None, f"tls/{host_port}", given / f"{ROUTER}.json5",
                {rid: str(given / f"{rid}.json5") for rid in robot_ids})
    out = Path(tempfile.mkdtemp(prefix=f"swarm-secure-{run}-"))
    creds = write_credentials(out, run, robot_ids, hosts=[host] if host else [],
                              router=connect, listen=f"tls/{host_port}")
    return (out, f"tls/{host_port}", creds.router_config,
            {rid: str(creds.client_configs[rid]) for rid in robot_ids})
