#!/usr/bin/env python3
"""The ROS 2 interface files of this package, from the project's IDL (idl/spikeservo/msg/*.idl).

Each IDL struct becomes one .msg with the same fields in the same order, types and bounds, and
each `<Type>_Constants` module becomes constants of the message it names, as rosidl itself maps
.msg to IDL. The .msg files are committed because a ROS 2 workspace builds them without this
project; test/msgs_match_idl_test.py fails when one differs from what the IDL gives.

    ros2/spikeservo_msgs/msgs_from_idl.py --check     # exit 1 and name the differences
    ros2/spikeservo_msgs/msgs_from_idl.py --write     # rewrite msg/ from idl/
"""

import argparse
import pathlib
import re
import sys

HERE = pathlib.Path(__file__).resolve().parent
IDL_DIR = HERE.parents[1] / "idl" / "spikeservo" / "msg"
MSG_DIR = HERE / "msg"

PRIMITIVES = {
    "boolean": "bool", "octet": "byte", "char": "char", "int8": "int8", "uint8": "uint8",
    "int16": "int16", "uint16": "uint16", "int32": "int32", "uint32": "uint32", "int64": "int64",
    "uint64": "uint64", "float": "float32", "double": "float64", "string": "string",
}


class IdlError(Exception):
    pass


def strip_comments(text):
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    return re.sub(r"//[^\n]*", "", text)


def msg_type(idl_type, where, bounds=None):
    """An IDL type (without array suffix) as a .msg type. `bounds` maps a constant's scoped name
    (`NodeStatus_Constants::MAX_ENDPOINTS`) to its value, for sequence bounds that name one: .msg
    bounds are literals."""
    t = idl_type.strip()
    m = re.fullmatch(r"sequence<\s*([\w:]+|string<\s*\d+\s*>)\s*(?:,\s*(\d+|[\w:]+))?\s*>", t)
    if m:
        inner = msg_type(m.group(1), where, bounds)
        bound = m.group(2)
        if bound and not bound.isdigit():
            if bound not in (bounds or {}):
                raise IdlError(f"{where}: the sequence bound '{bound}' is no constant of this file")
            bound = bounds[bound]
        return f"{inner}[<={bound}]" if bound else f"{inner}[]"
    m = re.fullmatch(r"string<\s*(\d+)\s*>", t)
    if m:
        return f"string<={m.group(1)}"
    if t in PRIMITIVES:
        return PRIMITIVES[t]
    if re.fullmatch(r"[A-Z]\w*", t):
        return t  # a message of this package
    raise IdlError(f"{where}: no ROS 2 type for IDL type '{t}'")


def parse_idl(path):
    """(structs, constants): structs maps a name to its [(msg type, field)] list, constants a type
    name to its [(msg type, NAME, value)] list. Keys (@key) are reported separately."""
    text = strip_comments(path.read_text())
    structs, constants, keyed, bounds = {}, {}, set(), {}
    for m in re.finditer(r"module\s+(\w+)_Constants\s*\{(.*?)\};", text, flags=re.S):
        consts = []
        for c in re.finditer(r"const\s+(\w+)\s+(\w+)\s*=\s*([^;]+);", m.group(2)):
            consts.append((msg_type(c.group(1), f"{path.name}: {c.group(2)}"), c.group(2), c.group(3).strip()))
            bounds[f"{m.group(1)}_Constants::{c.group(2)}"] = c.group(3).strip()
        constants[m.group(1)] = consts
    for m in re.finditer(r"struct\s+(\w+)\s*\{(.*?)\};", text, flags=re.S):
        fields = []
        for decl in m.group(2).split(";"):
            decl = " ".join(decl.split())
            if not decl:
                continue
            if decl.startswith("@key "):
                keyed.add(m.group(1))
                decl = decl[len("@key "):]
            f = re.fullmatch(r"(.+?)\s+(\w+)(?:\[(\d+)\])?", decl)
            if not f:
                raise IdlError(f"{path.name}: cannot read the field '{decl}' of {m.group(1)}")
            t = msg_type(f.group(1), f"{path.name}: {m.group(1)}.{f.group(2)}", bounds)
            fields.append((f"{t}[{f.group(3)}]" if f.group(3) else t, f.group(2)))
        structs[m.group(1)] = fields
    return structs, constants, keyed


def expected_msgs():
    """Every .msg file's text, by file name, from idl/."""
    out = {}
    for idl in sorted(IDL_DIR.glob("*.idl")):
        structs, constants, keyed = parse_idl(idl)
        for name, fields in structs.items():
            lines = [f"# From idl/spikeservo/msg/{idl.name} (ros2/spikeservo_msgs/msgs_from_idl.py): units, frames",
                     "# and signs are in the IDL's comments. The wire type is spikeservo::msg::dds_::" + name + "_."]
            if name in keyed:
                lines.append("# The IDL keys this type by `node`; .msg cannot, so a ROS 2 endpoint of this type does not")
                lines.append("# match the services' (docs/interop.md).")
            for t, c, v in constants.get(name, []):
                lines.append(f"{t} {c}={v}")
            if constants.get(name):
                lines.append("")
            lines += [f"{t} {f}" for t, f in fields]
            out[f"{name}.msg"] = "\n".join(lines) + "\n"
    return out


def differences():
    want = expected_msgs()
    have = {p.name: p.read_text() for p in MSG_DIR.glob("*.msg")}
    problems = []
    for name in sorted(set(want) | set(have)):
        if name not in have:
            problems.append(f"msg/{name} is missing")
        elif name not in want:
            problems.append(f"msg/{name} has no struct in idl/")
        elif have[name] != want[name]:
            problems.append(f"msg/{name} differs from idl/")
    return problems


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    group = ap.add_mutually_exclusive_group(required=True)
    group.add_argument("--check", action="store_true")
    group.add_argument("--write", action="store_true")
    a = ap.parse_args()
    if a.write:
        MSG_DIR.mkdir(exist_ok=True)
        for old in MSG_DIR.glob("*.msg"):
            old.unlink()
        for name, text in expected_msgs().items():
            (MSG_DIR / name).write_text(text)
        return 0
    problems = differences()
    for p in problems:
        print(p, file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
