"""``robot-emulator``: one emulated robot, the firmware behind a gateway's link.

    robot-emulator --run paper-epuck-experiment --id G1 --hardware epuck --pty /tmp/G1.tty
    robot-emulator --run paper-epuck-experiment --id G1 --hardware pipuck --i2c-socket /tmp/G1.i2c

It fetches its robot's configuration from the world server, checks that the
world's sensor ring is the model's, then is the robot: it subscribes to its
robot's sense key and answers each sense packet with an act of the wheel
speeds its firmware was given, and speaks the robot's protocol to the
gateway. Its liveliness token (the world's "robot alive") is declared once
a gateway has talked to it. Exit status: 0 on SIGINT/SIGTERM, 1 world gone
or unreachable, 2 usage error.
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import signal
import sys
import threading
import zlib

import msgpack
import zenoh

from robot_agent import keys
from robot_agent.hardware.calibration import CalibrationError, load_calibration
from robot_agent.hardware.models import HARDWARE_MODEL, MODELS
from robot_agent.protocol import ActPacket, PacketError, decode_sense, encode_act
from robot_agent.zenoh_link import (
    DEFAULT_ENDPOINT,
    ZenohConfigError,
    fetch_config,
    install_stop_signals,
    make_config,
    open_process_session,
)
from robot_emulator.body import EmulatedBody

log = logging.getLogger("robot_emulator")

#: Seconds without a sense packet, once the world has started, after which the
#: emulator reports the world gone and exits (a real robot would just sit).
WORLD_SILENCE = 5.0


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="robot-emulator", description=__doc__.split("\n\n")[0])
    p.add_argument("--run", required=True)
    p.add_argument("--id", required=True, dest="robot_id")
    p.add_argument("--hardware", choices=sorted(HARDWARE_MODEL), required=True)
    p.add_argument("--pty", metavar="PATH", help="epuck: where to put the pty's symlink")
    p.add_argument("--i2c-socket", metavar="PATH", help="pipuck: the fake I2C bus's socket")
    p.add_argument("--connect", action="append", default=[], metavar="ENDPOINT")
    p.add_argument("--zenoh-config", metavar="FILE")
    p.add_argument("--calibration", metavar="FILE",
                   help="the robot's curve (default: the published e-puck curve)")
    p.add_argument("--noise-raw", type=float, help="raw IR noise std (default: the file's)")
    p.add_argument("--seed", type=int, default=0, help="noise seed (mixed with the robot id)")
    p.add_argument("--latency", type=float, default=0.01, help="Bluetooth latency, s")
    p.add_argument("--jitter", type=float, default=0.005, help="+- uniform jitter, s")
    p.add_argument("--garble-first", action="store_true", help="corrupt the first reply")
    p.add_argument("--short-every", type=int, default=0, metavar="N",
                   help="cut the last bytes of every N-th binary reply")
    p.add_argument("--mute-after", type=float, metavar="S",
                   help="lose every reply from S s after the first request")
    p.add_argument("--corrupt-every", type=int, default=0, metavar="N",
                   help="pipuck: flip a byte of every N-th reply")
    p.add_argument("--selector", type=int, default=10,
                   help="pipuck: selector position (not 10: the robot does not answer)")
    p.add_argument("--config-timeout", type=float, default=30.0)
    p.add_argument("--exit-with-parent", type=int, metavar="PID")
    p.add_argument("-v", "--verbose", action="store_true")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format=f"[emu {args.robot_id}] %(levelname)s %(message)s")
    if args.hardware == "epuck" and not args.pty:
        print("robot-emulator: --hardware epuck needs --pty PATH", file=sys.stderr)
        return 2
    if args.hardware == "pipuck" and not args.i2c_socket:
        print("robot-emulator: --hardware pipuck needs --i2c-socket PATH", file=sys.stderr)
        return 2
    model = MODELS[HARDWARE_MODEL[args.hardware]]
    try:
        cal = load_calibration(args.calibration, model.name)
        conf = make_config("client", connect=args.connect or ([] if args.zenoh_config else
                                                             [DEFAULT_ENDPOINT]),
                           config_file=args.zenoh_config)
    except (CalibrationError, ZenohConfigError) as exc:
        print(f"robot-emulator: {exc}", file=sys.stderr)
        return 2
    stop = install_stop_signals()
    parent = args.exit_with_parent
    session, give_up = open_process_session(conf, args.config_timeout, stop, parent,
                                            "robot-emulator")
    if session is None:
        return 1
    try:
        try:
            config = fetch_config(session, args.run, args.robot_id, args.config_timeout, give_up)
        except (TimeoutError, RuntimeError) as exc:
            print(f"robot-emulator: {exc}", file=sys.stderr)
            return 1
        world_deg = [round(math.degrees(a), 6) for a in config.robot.sensor_angles]
        if world_deg != [round(a, 6) for a in cal.sensor_angles_deg]:
            print(f"robot-emulator: the world's sensor ring {world_deg} is not the robot's "
                  f"{list(cal.sensor_angles_deg)}: start the world with --set "
                  f"robot.sensor_angles_deg={list(cal.sensor_angles_deg)}", file=sys.stderr)
            return 2
        seed = (args.seed * 1_000_003 + zlib.crc32(args.robot_id.encode())) & 0xFFFFFFFF
        body = EmulatedBody(model, cal, config.robot.sensing_range, seed, args.noise_raw)
        return _serve(session, args, body, stop, parent, seed)
    finally:
        from robot_agent.main import arm_exit_timer

        arm_exit_timer()
        session.close()


def _serve(session: zenoh.Session, args: argparse.Namespace, body: EmulatedBody,
           stop: threading.Event, parent: int | None, seed: int) -> int:
    run, rid = args.run, args.robot_id
    lock = threading.Lock()
    token: list[object] = []
    alive_lock = threading.Lock()

    def connected() -> None:
        # the robot counts as alive for the world once its controller talks to it
        with alive_lock:
            if not token:
                token.append(session.liveliness().declare_token(keys.alive_key(run, rid)))
                log.info("%s: a gateway is talking to the robot; alive", rid)

    link: object
    if args.hardware == "epuck":
        from robot_emulator.pty_link import PtyLink
        from robot_emulator.sercom import SercomFirmware

        link = PtyLink(args.pty, SercomFirmware(body), lock, args.latency, args.jitter, seed,
                       args.garble_first, args.short_every, args.mute_after, connected)
    else:
        from robot_emulator.i2c import FakeI2CBusServer, PiPuckFirmware

        server = FakeI2CBusServer(args.i2c_socket, PiPuckFirmware(body, args.selector,
                                                                  args.corrupt_every), lock)
        server.on_first.append(connected)
        link = server
    pub = session.declare_publisher(keys.act_key(run, rid),
                                    congestion_control=zenoh.CongestionControl.BLOCK,
                                    express=True)
    last_sense = [0.0]

    def on_sense(sample: zenoh.Sample) -> None:
        try:
            p = decode_sense(sample.payload.to_bytes())
        except PacketError as exc:
            log.debug("sense: %s", exc)
            return
        body.on_sense(p)
        import time

        last_sense[0] = time.monotonic()
        v, omega = body.act()
        pub.put(encode_act(ActPacket(rid, p.tick, v, omega, (), "hardware")))

    def on_fault(sample: zenoh.Sample) -> None:
        try:
            order = msgpack.unpackb(sample.payload.to_bytes())
        except Exception:
            return
        if isinstance(order, dict) and order.get("kill") is True:
            log.warning("%s: killed by fault injection", rid)
            os.kill(os.getpid(), signal.SIGKILL)

    subs = [session.declare_subscriber(keys.sense_key(run, rid), on_sense),
            session.declare_subscriber(keys.fault_key(run, rid), on_fault)]
    import time

    code = 0
    try:
        while not stop.wait(0.2):
            if parent is not None and os.getppid() != parent:
                log.warning("%s: the launcher is gone; exiting", rid)
                break
            if last_sense[0] and time.monotonic() - last_sense[0] > WORLD_SILENCE:
                log.warning("%s: no sense packet from the world for %.0f s; exiting", rid,
                            WORLD_SILENCE)
                code = 1
                break
    finally:
        link.close()  # type: ignore[attr-defined]
        for e in [*token, *subs, pub]:
            try:
                e.undeclare()  # type: ignore[attr-defined]
            except Exception as exc:
                log.debug("undeclare: %s", exc)
    return code


if __name__ == "__main__":
    sys.exit(main())
