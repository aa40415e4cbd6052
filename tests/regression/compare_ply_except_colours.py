#!/usr/bin/env python3
"""Compares two binary little-endian PLY files byte for byte, except their colours.

    tests/regression/compare_ply_except_colours.py OLD.ply NEW.ply

For a change that may recolour coverage.ply and nothing else (the ramp of apps/README.md,
"coverage.ply"). The headers must be the same line for line once the ramp's comment line
(`comment flashcov ramp: ...`) and the tones' (`comment flashcov uncovered by reason ...`)
are left out of both; then every record of every element must be
the same bytes with its `red`, `green` and `blue` properties masked. Prints what it compared:
the header, each element's records and the properties compared and masked, how many records
changed colour, and the distinct colours among covered records (k >= 1) in each file.
Exit 0 when nothing but colours differs, 1 otherwise. Python 3 standard library only.
"""
import sys

SIZES = {"char": 1, "uchar": 1, "int8": 1, "uint8": 1, "short": 2, "ushort": 2, "int16": 2,
         "uint16": 2, "int": 4, "uint": 4, "int32": 4, "uint32": 4, "float": 4, "float32": 4,
         "double": 8, "float64": 8}
COLOURS = ("red", "green", "blue")
RAMP_COMMENT = "comment flashcov ramp:"
TONES_COMMENT = "comment flashcov uncovered by reason"
RECORDS_PER_READ = 1 << 20


def read_header(f):
    lines = []
    while True:
        line = f.readline()
        if not line:
            sys.exit(f"{f.name}: no end_header")
        lines.append(line.decode("ascii").rstrip("\n"))
        if lines[-1] == "end_header":
            return lines


def elements(lines, name):
    """[(element, count, [(property, size, item size or None)])] from a header; a list
    property's size is its count's."""
    if lines[:2] != ["ply", "format binary_little_endian 1.0"]:
        sys.exit(f"{name}: not a binary little-endian PLY")
    out = []
    for line in lines:
        words = line.split()
        if words[0] == "element":
            out.append((words[1], int(words[2]), []))
        elif words[0] == "property":
            if words[1] == "list":
                out[-1][2].append((words[4], SIZES[words[2]], SIZES[words[3]]))
            else:
                out[-1][2].append((words[2], SIZES[words[1]], None))
    return out


def layout(f, props):
    """(record size, {property: (offset, size)}, [(offset, count size, count)] of the lists),
    from the element's first record at f's position (left there): a list's count is taken
    from it and every record must repeat it (checked when compared)."""
    at, offsets, lists = 0, {}, []
    start = f.tell()
    for name, size, item in props:
        if item is None:
            offsets[name] = (at, size)
            at += size
        else:
            f.seek(start + at)
            count = int.from_bytes(f.read(size), "little")
            lists.append((at, size, count))
            offsets[name] = (at, size + count * item)
            at += size + count * item
    f.seek(start)
    return at, offsets, lists


def covered_colours(block, stride, offsets):
    """Distinct (red, green, blue) of the records with k >= 1 (of all records without k)."""
    chans = [block[offsets[c][0]::stride] for c in COLOURS]
    if "k" not in offsets:
        return set(zip(*chans))
    k0, ks = offsets["k"]
    covered = [any(b) for b in zip(*(block[k0 + i::stride] for i in range(ks)))]
    return {c for c, cov in zip(zip(*chans), covered) if cov}


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    old_name, new_name = sys.argv[1:]
    with open(old_name, "rb") as old, open(new_name, "rb") as new:
        old_head, new_head = read_header(old), read_header(new)
        strip = lambda h: [l for l in h if not l.startswith((RAMP_COMMENT, TONES_COMMENT))]
        ramp = [l for l in new_head if l.startswith(RAMP_COMMENT)]
        if strip(old_head) != strip(new_head):
            print("header: differs beyond the ramp comment")
            for a, b in zip(strip(old_head), strip(new_head)):
                if a != b:
                    print(f"  old: {a}\n  new: {b}")
            return 1
        print(f"header: {len(strip(new_head))} lines identical; the new one adds "
              f"{ramp[0] if ramp else '(no ramp comment)'}")
        for name, count, props in elements(new_head, new_name):
            stride, offsets, lists = layout(new, props)
            stride_old, _, lists_old = layout(old, props)
            if stride_old != stride or lists_old != lists:
                print(f"{name}: record layouts differ ({stride_old} vs {stride} bytes)")
                return 1
            masked = [offsets[c][0] for c in COLOURS if c in offsets]
            recoloured, colours_old, colours_new = 0, set(), set()
            left = count
            while left:
                n = min(left, RECORDS_PER_READ)
                a, b = bytearray(old.read(n * stride)), bytearray(new.read(n * stride))
                if len(a) != n * stride or len(b) != n * stride:
                    print(f"{name}: a file ends early")
                    return 1
                for at, size, c in lists:  # a count the first record did not have
                    want = c.to_bytes(size, "little")
                    for blk in (a, b):
                        if any(blk[at + i::stride] != want[i:i + 1] * n for i in range(size)):
                            print(f"{name}: a list count is not {c} in every record")
                            return 1
                if masked:
                    colours_old |= covered_colours(a, stride, offsets)
                    colours_new |= covered_colours(b, stride, offsets)
                    recoloured += sum(
                        1 for x, y in zip(zip(*(a[m::stride] for m in masked)),
                                          zip(*(b[m::stride] for m in masked))) if x != y)
                    for m in masked:
                        a[m::stride] = bytes(n)
                        b[m::stride] = bytes(n)
                if a != b:
                    first = next(i for i in range(len(a)) if a[i] != b[i])
                    print(f"{name}: record {count - left + first // stride} differs at byte "
                          f"{first % stride} of {stride}, not a colour")
                    return 1
                left -= n
            kept = [p[0] for p in props if p[0] not in COLOURS]
            print(f"{name}: {count} records of {stride} bytes; identical in "
                  f"{' '.join(kept)}" + (f"; {' '.join(c for c in COLOURS if c in offsets)} "
                                         f"masked, changed in {recoloured} records; distinct "
                                         f"colours of covered records (k >= 1): old "
                                         f"{len(colours_old)}, new {len(colours_new)}"
                                         if masked else ""))
        if old.read(1) or new.read(1):
            print("trailing bytes after the last element")
            return 1
    print("OK: only colours (and the ramp comment) differ")
    return 0


if __name__ == "__main__":
    sys.exit(main())
