"""Checks CDR bytes of visualization_msgs types against rosbags' ROS 2 Jazzy type store.

Usage: check_markers_cdr.py CASES_FILE
  CASES_FILE: lines "ROS_TYPE HEX" (little-endian CDR bodies without the encapsulation
  header), as for check_msgs.py.
Prints "fields ROS_TYPE f1,f2,..." for every type named, and per case "case ROS_TYPE JSON" with
the message decoded by rosbags; exits 2 if a case does not decode or rosbags re-encodes it to
other bytes.
"""
import json
import pathlib
import sys

from rosbags.typesys import Stores, get_typestore

from check_msgs import fail, to_plain


def main():
    store = get_typestore(Stores.ROS2_JAZZY)
    cases = [l.split() for l in pathlib.Path(sys.argv[1]).read_text().splitlines() if l.strip()]
    for typename in sorted({c[0] for c in cases}):
        if typename not in store.fielddefs:
            fail(f"rosbags' Jazzy store has no {typename}")
        print(f"fields {typename} {','.join(f[0] for f in store.fielddefs[typename][1])}")
    for typename, hexdata in cases:
        raw = b"\x00\x01\x00\x00" + bytes.fromhex(hexdata)
        try:
            msg = store.deserialize_cdr(raw, typename)
        except Exception as e:
            fail(f"{typename}: rosbags cannot decode the Rust bytes: {e}")
        again = bytes(store.serialize_cdr(msg, typename))
        if again[: len(raw)] != raw or any(again[len(raw):]):
            fail(f"{typename}: rosbags re-encodes to different bytes\n rust:    {raw.hex()}\n"
                 f" rosbags: {again.hex()}")
        print(f"case {typename} {json.dumps(to_plain(msg, store))}")
    print("done", flush=True)


if __name__ == "__main__":
    main()
