#!/usr/bin/env python3
"""Checks deburr_wire.py against ctypes and against the golden byte dumps.

    python3 ipc/python/check_wire.py ipc/golden/setpoint.txt ipc/golden/controller_feedback.txt

Prints the layout ctypes gives each structure (``struct`` and ``field`` lines), then decodes each
golden dump into the structure of its type name and prints the values (``decoded`` lines),
comparing them with the dump's own ``value`` lines. Exit status 1 on any difference, with a
``MISMATCH`` line saying which. It names no field itself, so it never needs editing when the
layout changes; ipc/wire-gen's tests run it and compare its ``field`` lines with the Rust
compiler's offsets. The same output format as ipc/include/check_wire.c.
"""

import ctypes
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import deburr_wire  # noqa: E402  (the layout check runs at import)


def read_golden(path):
    """(type name, size, bytes, {field: [value words]}) of a golden dump."""
    type_name, size, data, values = None, None, bytearray(), {}
    with open(path, encoding="ascii") as f:
        for line in f:
            line = line.rstrip("\r\n")
            if line.startswith("#") or not line.strip():
                continue
            key, _, rest = line.partition(" ")
            if key == "type":
                type_name = rest
            elif key == "size":
                size = int(rest)
            elif key == "bytes":
                data += bytes.fromhex(rest)
            elif key == "value":
                field, *words = rest.split(" ")
                values[field] = words
    return type_name, size, bytes(data), values


def scalars(value):
    """A ctypes field value as a list of Python numbers."""
    if isinstance(value, ctypes.Array):
        return list(value)
    return [value]


def number(word, like):
    """A dump word read as the kind of ``like`` (int or float)."""
    return float(word) if isinstance(like, float) else int(word)


def main(paths):
    failures = 0
    for cls in deburr_wire.STRUCTS:
        print(
            f"struct {cls.__name__} size {ctypes.sizeof(cls)} align {ctypes.alignment(cls)} "
            f"type {cls.type_name()}"
        )
        for name, ctype in cls._fields_:
            member = getattr(cls, name)
            count = getattr(ctype, "_length_", 1)
            print(f"field {cls.__name__} {name} offset {member.offset} size {member.size} count {count}")
    by_type = {cls.type_name(): cls for cls in deburr_wire.STRUCTS}
    for path in paths:
        type_name, size, data, values = read_golden(path)
        cls = by_type.get(type_name)
        if cls is None:
            print(f'MISMATCH {path}: type "{type_name}" is not in deburr_wire.py')
            failures += 1
            continue
        if size != ctypes.sizeof(cls) or len(data) != ctypes.sizeof(cls):
            print(
                f"MISMATCH {path}: {len(data)} bytes (size {size}) in the dump, "
                f"{cls.__name__} is {ctypes.sizeof(cls)}"
            )
            failures += 1
            continue
        decoded = cls.from_buffer_copy(data)
        for name, _ in cls._fields_:
            got = scalars(getattr(decoded, name))
            want = values.get(name)
            ok = want is not None and len(want) == len(got)
            ok = ok and all(number(w, g) == g for w, g in zip(want, got))
            shown = " ".join(repr(v) if isinstance(v, float) else str(v) for v in got)
            print(f"decoded {cls.__name__} {name} {shown}" + ("" if ok else "   <- MISMATCH with the dump's value line"))
            failures += not ok
    if failures:
        print(f"MISMATCH {failures} value(s) differ")
        return 1
    print("ok")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
