#!/usr/bin/env python3
"""Generate the test bags in tests/data with an independent writer, the
pure-Python `rosbags` library (see tests/py/requirements.txt).

Run from the repository root:

    python3 -m venv .venv && .venv/bin/pip install -r tests/py/requirements.txt
    .venv/bin/python tests/data/generate_bags.py

Everything is deterministic (fixed start time, seeded noise), so running it
again gives the same message values and times. The Rust tests in
tests/bag_*.rs assert the numbers written down here (counts, times, the
indices of bad samples); change both together.

Bags:
  runup/             MCAP bag directory (metadata.yaml v9, zstd chunks):
                     2000 -> 4600 rpm over 120 s at 50 Hz, load steps
                     200 -> 600 -> 1000 N*m at 40 s and 80 s (10 Hz)
  steady.mcap        60 s at 1200 rpm, 400 N*m
  coastdown.mcap     4600 -> 2000 rpm over 90 s
  bad_samples.mcap   short run-up with NaN, +Inf, negative, absurd samples,
                     spikes, a 5 s speed gap, a stalled sensor and one
                     truncated CDR payload; two publishers on shaft_speed
                     with different QoS
  joint_states.mcap  JointState (input_shaft, rad/s, N*m) + WrenchStamped
                     (torque.z) + the Float64 topics
  steady_sqlite3/    the steady run as sqlite3, metadata v9, schema 4
  steady_humble/     the steady run as Humble writes it: sqlite3 schema 3,
                     metadata v5 (derived from a rosbags v8 bag: the
                     message_definitions table and type hashes removed)
  steady_zstd_file/  the steady run, MCAP, rosbag2 file compression
                     (steady_zstd_file_0.mcap.zstd)
  steady_zstd_message/ the first 20 s of the steady run, sqlite3, rosbag2
                     per-message compression (each payload zstd)

Usage: generate_bags.py [NAME ...]   (default: all)
"""

from __future__ import annotations

import math
import shutil
import sqlite3
import sys
import tempfile
from pathlib import Path

import numpy as np
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from ruamel.yaml import YAML

HERE = Path(__file__).resolve().parent
MSG_DIR = HERE.parent.parent / 'msg'

# Bag start: 2023-11-14T22:13:20Z, in ns since the epoch.
START_NS = 1_700_000_000 * 1_000_000_000
SPEED_PERIOD_NS = 20_000_000  # 50 Hz
LOAD_PERIOD_NS = 100_000_000  # 10 Hz

SPEED_TOPIC = '/rig/shaft_speed'
LOAD_TOPIC = '/rig/mesh_load'
JOINT_TOPIC = '/rig/joint_states'
TORQUE_TOPIC = '/rig/torque'
FLOAT64 = 'std_msgs/msg/Float64'

# bad_samples.mcap: speed sample indices (50 Hz, k = 0 at START_NS) and what they hold.
BAD_DURATION_S = 20
BAD_NAN_INDEX = 100
BAD_INF_INDEX = 200
BAD_NEGATIVE_INDEX = 300  # -50 rpm
BAD_ABSURD_INDEX = 400  # 1e7 rpm
BAD_SPIKE_INDICES = (450, 451, 452)  # +3000 rpm on top of the ramp
BAD_GARBAGE_INDEX = 480  # payload: 00 01 00 00 de ad be (truncated Float64)
BAD_GAP_START_INDEX = 500  # no speed messages for k in [500, 750): 10 s .. 15 s
BAD_GAP_END_INDEX = 750
BAD_STALL_START_INDEX = 850  # from 17 s on: the value of sample 850 repeated exactly
BAD_GARBAGE_PAYLOAD = bytes([0x00, 0x01, 0x00, 0x00, 0xDE, 0xAD, 0xBE])

INFINITE = QosTime(2147483647, 4294967295)
ZERO = QosTime(0, 0)


def qos(reliability: QosReliability, durability: QosDurability, depth: int) -> Qos:
    """A keep-last profile with the other policies at their defaults."""
    return Qos(
        QosHistory.KEEP_LAST,
        depth,
        reliability,
        durability,
        ZERO,
        ZERO,
        QosLiveliness.AUTOMATIC,
        ZERO,
        False,
    )


RELIABLE_10 = qos(QosReliability.RELIABLE, QosDurability.VOLATILE, 10)
BEST_EFFORT_5 = qos(QosReliability.BEST_EFFORT, QosDurability.VOLATILE, 5)


def make_typestore():
    """Jazzy's standard types plus ours from msg/*.msg."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for path in sorted(MSG_DIR.glob('*.msg')):
        types.update(get_types_from_msg(path.read_text(), f'geared_rotor_monitor_msgs/msg/{path.stem}'))
    store.register(types)
    return store


STORE = make_typestore()
Float64 = STORE.types[FLOAT64]


def float64(value: float) -> bytes:
    return bytes(STORE.serialize_cdr(Float64(data=float(value)), FLOAT64))


def speed_series(duration_s: float, rpm_at, rng: np.random.Generator, noise_rpm: float):
    """(log_time_ns, rpm) at 50 Hz from 0 to duration_s inclusive."""
    n = int(round(duration_s * 1e9 / SPEED_PERIOD_NS)) + 1
    noise = rng.normal(0.0, noise_rpm, n)
    return [
        (START_NS + k * SPEED_PERIOD_NS, rpm_at(k * SPEED_PERIOD_NS / 1e9) + noise[k])
        for k in range(n)
    ]


def load_series(duration_s: float, nm_at, rng: np.random.Generator, noise_nm: float):
    """(log_time_ns, N*m) at 10 Hz from 0 to duration_s inclusive."""
    n = int(round(duration_s * 1e9 / LOAD_PERIOD_NS)) + 1
    noise = rng.normal(0.0, noise_nm, n)
    return [
        (START_NS + k * LOAD_PERIOD_NS, nm_at(k * LOAD_PERIOD_NS / 1e9) + noise[k])
        for k in range(n)
    ]


def write_bag(bag_dir: Path, streams, *, storage=StoragePlugin.MCAP, version=9, compress=False,
              compression_mode=None):
    """Write `streams` = [(topic, type, [qos], [(t_ns, payload bytes)])] in log-time order.

    `compress`: zstd chunks inside the storage file; `compression_mode`:
    rosbag2's own zstd compression, CompressionMode.FILE (each storage file
    compressed whole) or CompressionMode.MESSAGE (each payload)."""
    writer = Writer(bag_dir, version=version, storage_plugin=storage)
    if compress:
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    elif compression_mode is not None:
        writer.set_compression(compression_mode, CompressionFormat.ZSTD)
    with writer:
        events = []
        for topic, msgtype, profiles, samples in streams:
            conn = writer.add_connection(
                topic, msgtype, typestore=STORE, offered_qos_profiles=profiles
            )
            events.extend((t, i, conn, data) for i, (t, data) in enumerate(samples))
        events.sort(key=lambda e: (e[0], e[2].id, e[1]))
        for t, _, conn, data in events:
            writer.write(conn, t, data)


def single_file(name: str, streams, **kw) -> Path:
    """Write a bag in a scratch directory and keep only its .mcap file."""
    dst = HERE / name
    dst.unlink(missing_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        bag_dir = Path(tmp) / Path(name).stem
        write_bag(bag_dir, streams, **kw)
        shutil.move(str(bag_dir / f'{bag_dir.name}.mcap'), dst)
    return dst


def bag_dir(name: str, streams, **kw) -> Path:
    dst = HERE / name
    if dst.exists():
        shutil.rmtree(dst)
    write_bag(dst, streams, **kw)
    return dst


def encoded(series):
    return [(t, float64(v)) for t, v in series]


def runup():
    rng = np.random.default_rng(1)
    speed = speed_series(120, lambda t: 2000 + 2600 * t / 120, rng, 2.0)
    load = load_series(120, lambda t: 200 if t < 40 else (600 if t < 80 else 1000), rng, 3.0)
    return [
        (SPEED_TOPIC, FLOAT64, [RELIABLE_10], encoded(speed)),
        (LOAD_TOPIC, FLOAT64, [RELIABLE_10], encoded(load)),
    ]


def steady(duration_s: float = 60):
    rng = np.random.default_rng(2)
    speed = speed_series(duration_s, lambda t: 1200.0, rng, 1.0)
    load = load_series(duration_s, lambda t: 400.0, rng, 2.0)
    return [
        (SPEED_TOPIC, FLOAT64, [RELIABLE_10], encoded(speed)),
        (LOAD_TOPIC, FLOAT64, [RELIABLE_10], encoded(load)),
    ]


def coastdown():
    rng = np.random.default_rng(3)
    speed = speed_series(90, lambda t: 4600 - 2600 * t / 90, rng, 2.0)
    load = load_series(90, lambda t: 150.0, rng, 2.0)
    return [
        (SPEED_TOPIC, FLOAT64, [RELIABLE_10], encoded(speed)),
        (LOAD_TOPIC, FLOAT64, [RELIABLE_10], encoded(load)),
    ]


def bad_samples():
    rng = np.random.default_rng(4)
    ramp = speed_series(BAD_DURATION_S, lambda t: 2000 + 500 * t / BAD_DURATION_S, rng, 2.0)
    stalled_value = ramp[BAD_STALL_START_INDEX][1]
    speed = []
    for k, (t, v) in enumerate(ramp):
        if BAD_GAP_START_INDEX <= k < BAD_GAP_END_INDEX:
            continue
        if k == BAD_NAN_INDEX:
            v = math.nan
        elif k == BAD_INF_INDEX:
            v = math.inf
        elif k == BAD_NEGATIVE_INDEX:
            v = -50.0
        elif k == BAD_ABSURD_INDEX:
            v = 1e7
        elif k in BAD_SPIKE_INDICES:
            v += 3000.0
        elif k >= BAD_STALL_START_INDEX:
            v = stalled_value
        payload = BAD_GARBAGE_PAYLOAD if k == BAD_GARBAGE_INDEX else float64(v)
        speed.append((t, payload))
    load = load_series(BAD_DURATION_S, lambda t: 400.0, rng, 2.0)
    return [
        # Two recorded publishers that disagree: playback must fall back to the default.
        (SPEED_TOPIC, FLOAT64, [RELIABLE_10, BEST_EFFORT_5], speed),
        (LOAD_TOPIC, FLOAT64, [RELIABLE_10], encoded(load)),
    ]


def joint_states():
    rng = np.random.default_rng(5)
    duration_s = 20
    js_type = 'sensor_msgs/msg/JointState'
    ws_type = 'geometry_msgs/msg/WrenchStamped'
    JointState = STORE.types[js_type]
    WrenchStamped = STORE.types[ws_type]
    Header = STORE.types['std_msgs/msg/Header']
    Time = STORE.types['builtin_interfaces/msg/Time']
    Wrench = STORE.types['geometry_msgs/msg/Wrench']
    Vector3 = STORE.types['geometry_msgs/msg/Vector3']

    def rpm_at(t):
        return 1000 + 2000 * t / duration_s

    speed = speed_series(duration_s, rpm_at, rng, 2.0)
    effort_noise = rng.normal(0.0, 2.0, len(speed))
    js, ws = [], []
    angle = 0.0
    for k, (t, rpm) in enumerate(speed):
        rad_s = rpm * 2 * math.pi / 60
        effort = 300.0 + effort_noise[k]
        stamp = Time(sec=t // 1_000_000_000, nanosec=t % 1_000_000_000)
        js.append(
            (
                t,
                bytes(
                    STORE.serialize_cdr(
                        JointState(
                            header=Header(stamp=stamp, frame_id=''),
                            name=['input_shaft'],
                            position=np.array([angle], dtype=np.float64),
                            velocity=np.array([rad_s], dtype=np.float64),
                            effort=np.array([effort], dtype=np.float64),
                        ),
                        js_type,
                    )
                ),
            )
        )
        ws.append(
            (
                t,
                bytes(
                    STORE.serialize_cdr(
                        WrenchStamped(
                            header=Header(stamp=stamp, frame_id='torque_sensor'),
                            wrench=Wrench(
                                force=Vector3(x=0.0, y=0.0, z=0.0),
                                torque=Vector3(x=0.0, y=0.0, z=effort),
                            ),
                        ),
                        ws_type,
                    )
                ),
            )
        )
        angle = math.fmod(angle + rad_s * SPEED_PERIOD_NS / 1e9, 2 * math.pi)
    load = load_series(duration_s, lambda t: 300.0, rng, 2.0)
    return [
        (JOINT_TOPIC, js_type, [BEST_EFFORT_5], js),
        (TORQUE_TOPIC, ws_type, [RELIABLE_10], ws),
        (SPEED_TOPIC, FLOAT64, [RELIABLE_10], [(t, float64(v)) for t, v in speed]),
        (LOAD_TOPIC, FLOAT64, [RELIABLE_10], encoded(load)),
    ]


def humble_variant(name: str, streams):
    """Write a v8 sqlite3 bag with rosbags, then take it back to what Humble
    writes: schema 3 (no message_definitions, no type_description_hash) and
    metadata version 5."""
    dst = bag_dir(name, streams, storage=StoragePlugin.SQLITE3, version=8)
    (db,) = dst.glob('*.db3')
    con = sqlite3.connect(db)
    con.executescript(
        """
        DROP TABLE message_definitions;
        ALTER TABLE topics DROP COLUMN type_description_hash;
        UPDATE schema SET schema_version = 3, ros_distro = 'humble';
        VACUUM;
        """
    )
    con.close()
    yaml = YAML(typ='safe')
    yaml.default_flow_style = False
    meta_path = dst / 'metadata.yaml'
    meta = yaml.load(meta_path.read_text())
    info = meta['rosbag2_bagfile_information']
    info['version'] = 5
    for key in ('custom_data', 'ros_distro'):
        info.pop(key, None)
    for topic in info['topics_with_message_count']:
        topic['topic_metadata'].pop('type_description_hash', None)
    with meta_path.open('w') as f:
        yaml.dump(meta, f)


BAGS = {
    'runup': lambda: bag_dir('runup', runup(), compress=True),
    'steady.mcap': lambda: single_file('steady.mcap', steady()),
    'coastdown.mcap': lambda: single_file('coastdown.mcap', coastdown()),
    'bad_samples.mcap': lambda: single_file('bad_samples.mcap', bad_samples()),
    'joint_states.mcap': lambda: single_file('joint_states.mcap', joint_states()),
    'steady_sqlite3': lambda: bag_dir('steady_sqlite3', steady(), storage=StoragePlugin.SQLITE3),
    'steady_humble': lambda: humble_variant('steady_humble', steady()),
    'steady_zstd_file': lambda: bag_dir(
        'steady_zstd_file', steady(), compression_mode=CompressionMode.FILE
    ),
    'steady_zstd_message': lambda: bag_dir(
        'steady_zstd_message', steady(20), storage=StoragePlugin.SQLITE3,
        compression_mode=CompressionMode.MESSAGE,
    ),
}


def main() -> int:
    """Write every bag, or only those named on the command line."""
    names = sys.argv[1:] or list(BAGS)
    for name in names:
        if name not in BAGS:
            print(f'unknown bag {name}; known: {", ".join(BAGS)}', file=sys.stderr)
            return 2
        BAGS[name]()
    total = sum(p.stat().st_size for p in HERE.rglob('*') if p.is_file() and p.suffix != '.py')
    print(f'wrote test bags: {total} bytes in total')
    return 0


if __name__ == '__main__':
    sys.exit(main())
