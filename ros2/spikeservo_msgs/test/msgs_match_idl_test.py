"""The ROS 2 messages against the project's IDL: same types, fields, order, bounds, constants."""

import pathlib
import re
import sys

import pytest

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
import msgs_from_idl  # noqa: E402


def test_every_committed_msg_is_what_the_idl_gives():
    assert msgs_from_idl.differences() == []


def test_the_package_lists_every_message_and_is_named_for_the_wire_type_names():
    cmake = (HERE.parent / "CMakeLists.txt").read_text()
    listed = set(re.findall(r"msg/(\w+)\.msg", cmake))
    assert listed == {p.stem for p in (HERE.parent / "msg").glob("*.msg")}
    assert "<name>spikeservo</name>" in (HERE.parent / "package.xml").read_text()
    assert "project(spikeservo)" in cmake


def test_the_mapping_keeps_order_types_and_bounds(tmp_path):
    idl = tmp_path / "T.idl"
    idl.write_text("""
module spikeservo { module msg {
module T_Constants { const uint8 A = 1; const uint32 MAX_NAMES = 8; };
struct T {
  @key string<64> name;  // a comment; with a semicolon
  double x[4];
  sequence<uint8> raw;
  sequence<Vector3, 16> points;
  sequence<string<24>, T_Constants::MAX_NAMES> names;
  boolean ok;
  float f;
  int64 k;
};
}; };
""")
    structs, constants, keyed = msgs_from_idl.parse_idl(idl)
    assert structs["T"] == [("string<=64", "name"), ("float64[4]", "x"), ("uint8[]", "raw"),
                            ("Vector3[<=16]", "points"), ("string<=24[<=8]", "names"), ("bool", "ok"),
                            ("float32", "f"), ("int64", "k")]
    assert constants["T"] == [("uint8", "A", "1"), ("uint32", "MAX_NAMES", "8")]
    assert keyed == {"T"}


def test_a_sequence_bound_naming_an_unknown_constant_is_an_error_naming_the_field(tmp_path):
    idl = tmp_path / "V.idl"
    idl.write_text("module m { struct V { sequence<uint8, V_Constants::MISSING> v; }; };")
    with pytest.raises(msgs_from_idl.IdlError, match=r"V\.idl: V\.v: .*V_Constants::MISSING"):
        msgs_from_idl.parse_idl(idl)


def test_a_type_with_no_ros2_counterpart_is_an_error_naming_the_field(tmp_path):
    idl = tmp_path / "U.idl"
    idl.write_text("module m { struct U { long double z; }; };")
    with pytest.raises(msgs_from_idl.IdlError, match=r"U\.idl: U\.z"):
        msgs_from_idl.parse_idl(idl)


def test_a_changed_msg_is_reported(tmp_path, monkeypatch):
    msg_dir = tmp_path / "msg"
    msg_dir.mkdir()
    for name, text in msgs_from_idl.expected_msgs().items():
        (msg_dir / name).write_text(text)
    (msg_dir / "State.msg").write_text((msg_dir / "State.msg").read_text().replace("float64 sim_time_s", "float32 sim_time_s"))
    (msg_dir / "Extra.msg").write_text("uint8 x\n")
    (msg_dir / "Command.msg").unlink()
    monkeypatch.setattr(msgs_from_idl, "MSG_DIR", msg_dir)
    assert msgs_from_idl.differences() == ["msg/Command.msg is missing", "msg/Extra.msg has no struct in idl/",
                                           "msg/State.msg differs from idl/"]
