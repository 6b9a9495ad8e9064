"""MCAP with ROS 2 messages: spmkin's reader on bags written with the libraries directly, its
writer read back with mcap's reader and mcap-ros2-support's decoder, the stream's records equal
from CSV and from MCAP, and the covariance equal to the library's."""

import io
import sys

import numpy as np
import pytest

pytest.importorskip("mcap_ros2")
from mcap.reader import make_reader  # noqa: E402
from mcap_ros2.decoder import DecoderFactory  # noqa: E402
from mcap_ros2.writer import Writer  # noqa: E402

from spmkin import Design, Tracker, inverse_kinematics  # noqa: E402
from spmkin.errors import InputError, UnknownSensorError  # noqa: E402
from spmkin.stream import LineParser, RecordWriter, StreamSolver, process_lines  # noqa: E402
from spmkin.stream import mcap as smcap  # noqa: E402
from spmkin.stream.loop import LatencyHistogram, run_stream  # noqa: E402
from spmkin.stream.sinks import COV_FIELDS, RecordBatch  # noqa: E402

SENSORS = ("theta1A", "theta1B", "theta1C", "theta3A")
ROS_NAMES = {"theta1A": "motor_a", "theta1B": "motor_b", "theta1C": "motor_c",
             "theta3A": "passive_a"}
# the definitions as a ROS 2 bag stores them, written out here (not spmkin's copy)
JOINT_STATE_DEF = """std_msgs/Header header
string[] name
float64[] position
float64[] velocity
float64[] effort
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
"""


def samples(n=40, seed=1):
    d = Design.preset("haptic")
    rng = np.random.default_rng(seed)
    phi = np.cumsum(rng.normal(0, 0.02, n)) + 0.3
    R = d.central_rotation(phi)
    joints = inverse_kinematics(d, R).joints[:, [0, 1, 2, 6]]
    t = 0.001 * np.arange(n) + 12.5
    return d, t, joints


def library_bag(path, t, joints, names, topic="/joint_states", extra=None):
    """A bag written with mcap-ros2-support directly (never spmkin's writer)."""
    with open(path, "wb") as fh:
        w = Writer(fh)
        schema = w.register_msgdef("sensor_msgs/msg/JointState", JOINT_STATE_DEF)
        for i, (ti, row) in enumerate(zip(t, joints, strict=True)):
            ns = round(ti * 1e9)
            msg = {"header": {"stamp": {"sec": ns // 10**9, "nanosec": ns % 10**9},
                              "frame_id": "base"},
                   "name": list(names), "position": [float(v) for v in row],
                   "velocity": [], "effort": []}
            if extra is not None:
                msg = extra(i, msg)
            w.write_message(topic, schema, msg, log_time=ns)
        w.finish()


def test_reader_on_a_library_bag_with_a_joint_map(tmp_path):
    _, t, joints = samples()
    path = tmp_path / "bag.mcap"
    # the bag's joints in another order, with a joint spmkin does not know
    order = [3, 1, 0, 2]
    names = [ROS_NAMES[SENSORS[k]] for k in order] + ["gripper"]
    library_bag(path, t, np.column_stack([joints[:, order], np.zeros(len(t))]), names)
    mapfile = tmp_path / "map.toml"
    mapfile.write_text("[joints]\n" + "".join(f'{r} = "{s}"\n' for s, r in ROS_NAMES.items()))
    got = smcap.read_joint_states(path, "/joint_states", SENSORS,
                                  smcap.load_joint_map(mapfile))
    assert got.bad == [] and got.n == len(t)
    np.testing.assert_array_equal(got.values, joints)  # rad, exactly as stored
    stamps = np.array([round(x * 1e9) for x in t])
    np.testing.assert_array_equal(got.t, stamps // 10**9 + (stamps % 10**9) * 1e-9)
    # names that are already sensor names need no map
    library_bag(path, t, joints, SENSORS)
    np.testing.assert_array_equal(smcap.read_joint_states(path, "/joint_states",
                                                          SENSORS).values, joints)


def test_bad_messages_are_bad_input_records(tmp_path):
    _, t, joints = samples(6)
    path = tmp_path / "bag.mcap"

    def spoil(i, msg):
        if i == 1:  # a missing joint
            msg["name"], msg["position"] = msg["name"][:3], msg["position"][:3]
        if i == 2:  # stamps go back
            msg["header"]["stamp"] = {"sec": 1, "nanosec": 0}
        if i == 3:
            msg["position"][0] = float("nan")
        if i == 4:
            msg["position"][1] = 7.0  # 401 deg
        return msg

    library_bag(path, t, joints, SENSORS, extra=spoil)
    got = smcap.read_joint_states(path, "/joint_states", SENSORS)
    assert got.rows.tolist() == [0, 5]
    messages = {pos: m for pos, _, m in got.bad}
    assert messages[1] == "joint theta3A is missing"
    assert messages[2].startswith("stamp t = 1.0 s is before the previous sample's")
    assert messages[3] == "joint theta1A is not finite: nan rad"
    assert messages[4].startswith("joint theta1B is out of range: 7.0 rad")


def test_topics_files_and_maps_refused_in_one_line(tmp_path):
    _, t, joints = samples(3)
    path = tmp_path / "bag.mcap"
    library_bag(path, t, joints, SENSORS)
    with pytest.raises(smcap.McapInputError,
                       match=r"Expected --topic as a topic of .* \(/joint_states\), got '/js'"):
        next(smcap.joint_state_batches(path, "/js"))
    notmcap = tmp_path / "x.mcap"
    notmcap.write_text("t,theta1A\n0,1\n")
    with pytest.raises(smcap.McapInputError, match="Expected .* as an MCAP file, got"):
        smcap.read_joint_states(notmcap, "/joint_states", SENSORS)
    with pytest.raises(smcap.McapInputError, match="readable MCAP file"):
        smcap.read_joint_states(tmp_path / "missing.mcap", "/joint_states", SENSORS)
    # a corrupt chunk (bytes of the compressed data flipped; the summary intact)
    data = bytearray(path.read_bytes())
    for k in range(60, 120):
        data[k] ^= 0xFF
    bad = tmp_path / "corrupt.mcap"
    bad.write_bytes(bytes(data))
    with pytest.raises(InputError, match="corrupt|MCAP"):
        smcap.read_joint_states(bad, "/joint_states", SENSORS)
    with pytest.raises(UnknownSensorError):
        smcap.load_joint_map({"joints": {"m": "theta4A"}})
    with pytest.raises(InputError, match=r"Expected the joint map as one table \[joints\]"):
        smcap.load_joint_map({"motor_a": "theta1A"})
    broken = tmp_path / "map.toml"
    broken.write_text("[joints\n")
    with pytest.raises(InputError, match="as TOML"):
        smcap.load_joint_map(broken)


def test_missing_extra_is_a_typed_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "mcap_ros2.writer", None)  # as if not installed
    with pytest.raises(smcap.MissingExtraError, match=r"pip install spmkin\[ros\]"):
        smcap.McapRecordWriter(io.BytesIO())


def _csv_lines(t, joints):
    deg = np.degrees(joints)
    return [("t," + ",".join(SENSORS)).encode()] + [
        (repr(float(ti)) + "," + ",".join(repr(float(v)) for v in row)).encode()
        for ti, row in zip(t, deg, strict=True)]


def _records_from_mcap(d, path, covariance=False):
    solver = StreamSolver(d, SENSORS, np.radians(0.04), covariance=covariance)
    parser = smcap.JointStateParser(SENSORS)
    captured = []

    class Capture:
        dropped = 0

        def write(self, records):
            captured.append(records)

        def close(self):
            pass

    run_stream(smcap.joint_state_batches(path, "/joint_states", batch=7), parser, solver,
               Capture(), LatencyHistogram())
    return RecordBatch(np.concatenate([r.table for r in captured]),
                       np.concatenate([r.status for r in captured]),
                       [e for r in captured for e in r.error])


def test_stream_records_equal_from_csv_and_from_mcap(tmp_path):
    d, t, joints = samples()
    joints[5, 3] = 2.0  # an inconsistent passive reading: a flagged record
    path = tmp_path / "bag.mcap"
    library_bag(path, t, joints, SENSORS)
    from_mcap = _records_from_mcap(d, path, covariance=True)
    solver = StreamSolver(d, SENSORS, np.radians(0.04), covariance=True)
    from_csv, bad = process_lines(_csv_lines(t, joints), LineParser(SENSORS), solver)
    assert bad == 0 and from_csv.n == from_mcap.n == len(t)
    assert from_csv.status.tolist() == from_mcap.status.tolist()
    assert from_csv.status[5] != 0
    # t: the CSV's repr and the stamp's nanoseconds are the same times to 1 ns
    np.testing.assert_allclose(from_csv.table[:, 0], from_mcap.table[:, 0], atol=1e-9, rtol=0)
    # the readings differ by the last bit of deg -> rad: records equal to rounding
    np.testing.assert_allclose(from_csv.table[:, 1:], from_mcap.table[:, 1:], rtol=1e-9,
                               atol=1e-12)


def test_writer_read_back_with_the_libraries_and_covariance_of_the_library(tmp_path):
    d, t, joints = samples(25)
    path = tmp_path / "bag.mcap"
    library_bag(path, t, joints, SENSORS)
    records = _records_from_mcap(d, path, covariance=True)
    out = tmp_path / "out.mcap"
    with open(out, "wb") as fh:
        w = smcap.McapRecordWriter(fh)
        w.write(records)
        w.close()
    # the library's covariance for the same readings, the same way (one tracker, in order)
    tracked = Tracker(d, SENSORS, np.radians(0.04)).run(
        {s: joints[:, i] for i, s in enumerate(SENSORS)})
    imu, status = [], []
    with open(out, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            (imu if channel.topic == "/spmkin/orientation" else status).append(
                (schema.name, message.log_time, decoded))
    assert len(imu) == len(status) == len(t)
    assert {s for s, _, _ in imu} == {"sensor_msgs/msg/Imu"}
    assert {s for s, _, _ in status} == {"diagnostic_msgs/msg/DiagnosticStatus"}
    for i, (_, log_time, m) in enumerate(imu):
        q = records.table[i, 4:8]  # w, x, y, z
        assert [m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w] == \
            [q[1], q[2], q[3], q[0]]
        cov = np.array(m.orientation_covariance).reshape(3, 3)
        np.testing.assert_array_equal(cov, cov.T)
        np.testing.assert_allclose(cov, tracked.covariance[i], rtol=1e-12, atol=0)
        assert m.angular_velocity_covariance[0] == -1.0
        assert m.linear_acceleration_covariance[0] == -1.0
        stamp = m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
        assert stamp == log_time == round(t[i] * 1e9)
        assert m.header.frame_id == "spmkin_base"
    assert status[0][2].level == smcap.LEVEL_OK and status[0][2].message == "ok"
    keys = {kv.key: kv.value for kv in status[0][2].values}
    assert keys["status"] == "ok" and float(keys["t"]) == records.table[0, 0]
    # the six CSV entries are the upper triangle of the same matrix
    six = records.table[:, 10:16]
    full = np.array([np.array(m.orientation_covariance) for _, _, m in imu])
    np.testing.assert_array_equal(six, full[:, [0, 1, 2, 4, 5, 8]])
    assert len(COV_FIELDS) == 6


def test_records_without_orientation_only_on_the_status_topic(tmp_path):
    d, t, joints = samples(4)
    joints[1] = [np.radians(170.0), np.radians(-170.0), np.radians(10.0), 0.0]  # unreachable
    path = tmp_path / "bag.mcap"
    library_bag(path, t, joints, SENSORS)
    records = _records_from_mcap(d, path)
    out = io.BytesIO()
    w = smcap.McapRecordWriter(out, message="quaternion")
    w.write(records)
    w.close()
    assert w.counts == {"orientation": 3, "status": 4}
    out.seek(0)
    msgs = [(c.topic, m) for _, c, _, m in
            make_reader(out, decoder_factories=[DecoderFactory()]).iter_decoded_messages()]
    levels = [m.level for topic, m in msgs if topic == "/spmkin/status"]
    assert levels == [0, 2, 0, 0]
    quats = [m for topic, m in msgs if topic == "/spmkin/orientation"]
    assert quats[0].quaternion.w == records.table[0, 4]


def test_spmkin_joint_state_writer_read_by_the_libraries(tmp_path):
    _, t, joints = samples(5)
    path = tmp_path / "sim.mcap"
    smcap.write_joint_states(path, t, {s: joints[:, i] for i, s in enumerate(SENSORS)},
                             names=ROS_NAMES)
    with open(path, "rb") as fh:
        msgs = [m for _, _, _, m in make_reader(
            fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages()]
    assert [list(m.name) for m in msgs] == [[ROS_NAMES[s] for s in SENSORS]] * 5
    np.testing.assert_array_equal([list(m.position) for m in msgs], joints)


def test_csv_writer_covariance_columns_equal_the_table():
    d, t, joints = samples(3)
    solver = StreamSolver(d, SENSORS, np.radians(0.04), covariance=True)
    records, _ = process_lines(_csv_lines(t, joints), LineParser(SENSORS), solver)
    out = io.BytesIO()
    RecordWriter("csv", out, covariance=True, orientation="quat-xyzw").write(records)
    lines = out.getvalue().decode().splitlines()
    assert lines[0] == "t,qx,qy,qz,qw,sigma_deg,status,error," + ",".join(COV_FIELDS)
    cells = lines[1].split(",")
    # %.16g, the house format: equal to 16 significant digits
    np.testing.assert_allclose([float(c) for c in cells[8:]], records.table[0, 10:16],
                               rtol=1e-15, atol=0)
    assert float(cells[4]) == pytest.approx(records.table[0, 4], rel=1e-15)


def test_calibration_log_from_a_library_bag(tmp_path):
    _, t, joints = samples(5)
    path = tmp_path / "bag.mcap"
    library_bag(path, t, np.column_stack([joints, np.zeros(5)]), [*SENSORS, "gripper"])
    sensors, z = smcap.log_from_bag(path)
    assert sensors == SENSORS
    np.testing.assert_array_equal(z, joints)
    library_bag(path, t, joints[:, :3], SENSORS[:3])
    with pytest.raises(smcap.McapInputError, match="message 0 of /joint_states .* theta3A is "
                                                   "missing"):
        smcap.log_from_bag(path, sensors=SENSORS)


def test_cdr_bytes_equal_the_general_encoder():
    from mcap_ros2._dynamic import serialize_dynamic

    from spmkin.stream import cdr
    rng = np.random.default_rng(3)
    enc = {k: serialize_dynamic(k, v)[k] for k, v in smcap.MSGDEFS.items()}
    for frame in ("", "b", "spmkin_base", "abcdefgh"):
        v = rng.normal(size=37).tolist()
        header = {"stamp": {"sec": 5, "nanosec": 7}, "frame_id": frame}
        imu = {"header": header, "orientation": dict(zip("xyzw", v[:4], strict=True)),
               "orientation_covariance": v[4:13],
               "angular_velocity": dict(zip("xyz", v[13:16], strict=True)),
               "angular_velocity_covariance": v[16:25],
               "linear_acceleration": dict(zip("xyz", v[25:28], strict=True)),
               "linear_acceleration_covariance": v[28:37]}
        assert enc["sensor_msgs/msg/Imu"](imu) == cdr.imu(5, 7, frame, v)
        q = {"header": header, "quaternion": dict(zip("xyzw", v[:4], strict=True))}
        assert enc["geometry_msgs/msg/QuaternionStamped"](q) == \
            cdr.quaternion_stamped(5, 7, frame, v[:4])
        d = {"level": 2, "name": "spmkin stream", "message": "glitch: é" + frame,
             "hardware_id": frame, "values": [{"key": "t", "value": "0.1"},
                                              {"key": "status", "value": frame}]}
        assert enc["diagnostic_msgs/msg/DiagnosticStatus"](d) == cdr.diagnostic_status(
            2, "spmkin stream", "glitch: é" + frame, frame, [("t", "0.1"), ("status", frame)])


def test_joint_state_decoder_equals_the_general_decoder(tmp_path):
    from spmkin.stream import cdr
    rng = np.random.default_rng(5)
    path = tmp_path / "bag.mcap"
    with open(path, "wb") as fh:
        w = Writer(fh)
        schema = w.register_msgdef("sensor_msgs/msg/JointState", JOINT_STATE_DEF)
        for i in range(40):
            k = int(rng.integers(0, 6))
            w.write_message("/j", schema, {
                "header": {"stamp": {"sec": i, "nanosec": 3 * i}, "frame_id": "f" * (i % 7)},
                "name": ["n" * int(rng.integers(0, 9)) for _ in range(k)],
                "position": rng.normal(size=k).tolist(),
                "velocity": rng.normal(size=int(rng.integers(0, 3))).tolist(),
                "effort": rng.normal(size=i % 2).tolist()}, log_time=i)
        w.finish()
    with open(path, "rb") as fh:
        for _, _, message, ref in make_reader(
                fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            got = cdr.joint_state(message.data)
            assert (got.header.stamp.sec, got.header.stamp.nanosec, got.header.frame_id) == \
                (ref.header.stamp.sec, ref.header.stamp.nanosec, ref.header.frame_id)
            assert got.name == list(ref.name)
            for f in ("position", "velocity", "effort"):
                assert getattr(got, f) == list(getattr(ref, f))
            with pytest.raises(ValueError):
                cdr.joint_state(message.data[: len(message.data) // 2 + 1] if got.position
                                else message.data[:6])


def test_joint_state_bytes_equal_the_general_encoder():
    from mcap_ros2._dynamic import serialize_dynamic

    from spmkin.stream import cdr
    enc = serialize_dynamic("sensor_msgs/msg/JointState", JOINT_STATE_DEF)[
        "sensor_msgs/msg/JointState"]
    rng = np.random.default_rng(9)
    for k in range(6):
        names = ["j" * int(rng.integers(0, 7)) for _ in range(k)]
        pos = rng.normal(size=k).tolist()
        ref = enc({"header": {"stamp": {"sec": k, "nanosec": 9}, "frame_id": "x" * k},
                   "name": names, "position": pos, "velocity": [], "effort": []})
        assert cdr.joint_state_bytes(k, 9, "x" * k, names, pos) == ref
