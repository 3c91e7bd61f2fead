"""Checks msg/*.msg with rosbags (an independent .msg parser and CDR codec).

Usage: check_msgs.py MSG_DIR CASES_FILE
  MSG_DIR: the package's msg/ directory (every *.msg is parsed and registered as dcm_walking/msg/*).
  CASES_FILE: lines "ROS_TYPE HEX" with little-endian CDR bodies serialized by the Rust structs
  (no encapsulation header), e.g. "geometry_msgs/msg/PointStamped 0000...".
Prints, per parsed type, "type NAME field1,field2,..." and "const NAME CONST VALUE"; per case,
"case ROS_TYPE JSON" with the message decoded by rosbags (fields in .msg order). Exits 2 if a
.msg does not parse, a case does not decode, or rosbags re-encodes a decoded case to different
bytes (i.e. the Rust bytes are not exactly what a ROS 2 peer would send).
"""
import json
import pathlib
import sys

import numpy as np
from rosbags.typesys import Stores, get_typestore, get_types_from_msg


def fail(message):
    print(f"FAIL: {message}", file=sys.stderr, flush=True)
    sys.exit(2)


def to_plain(value, store):
    """A decoded message as plain JSON data, fields in .msg order (constants left out)."""
    if isinstance(value, np.ndarray):
        return [to_plain(v, store) for v in value.tolist()]
    if isinstance(value, (list, tuple)):
        return [to_plain(v, store) for v in value]
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating,)):
        return float(value)
    if hasattr(value, "__msgtype__"):
        fields = store.fielddefs[value.__msgtype__][1]
        return {name: to_plain(getattr(value, name), store) for name, _ in fields}
    return value


def main():
    msg_dir, cases_file = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
    store = get_typestore(Stores.ROS2_HUMBLE)
    types = {}
    for path in sorted(msg_dir.glob("*.msg")):
        name = f"dcm_walking/msg/{path.stem}"
        try:
            types.update(get_types_from_msg(path.read_text(), name))
        except Exception as e:  # rosbags raises its own parse errors
            fail(f"{path} does not parse: {e}")
    store.register(types)
    for name in sorted(types):
        consts, fields = types[name][0], types[name][1]
        print(f"type {name} {','.join(f[0] for f in fields)}")
        for cname, ctype, cvalue in consts:
            print(f"const {name} {cname} {cvalue}")
    for line in cases_file.read_text().splitlines():
        if not line.strip():
            continue
        typename, hexdata = line.split()
        body = bytes.fromhex(hexdata)
        raw = b"\x00\x01\x00\x00" + body
        try:
            msg = store.deserialize_cdr(raw, typename)
        except Exception as e:
            fail(f"{typename}: rosbags cannot decode the Rust bytes: {e}")
        again = bytes(store.serialize_cdr(msg, typename))
        # CDR pads the end to the alignment of nothing; compare the meaningful prefix exactly
        # and require any extra tail to be padding.
        if again[: len(raw)] != raw or any(again[len(raw):]):
            fail(f"{typename}: rosbags re-encodes to different bytes\n rust:    {raw.hex()}\n"
                 f" rosbags: {again.hex()}")
        print(f"case {typename} {json.dumps(to_plain(msg, store))}")
    print("done", flush=True)


if __name__ == "__main__":
    main()
