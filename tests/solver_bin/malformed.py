"""Malformed .nl inputs for the reader tests: truncations at every segment boundary, random truncations,
random bytes, header counts that disagree with the body, unknown operators and segments, refused features.

``cases(tmp)`` returns a list of ``Case(name, data, must_fail)``; must_fail=False means only "no crash,
a clean exit" is required (e.g. a text file cut inside its last number can still be a valid file)."""
from __future__ import annotations

import random
import re
from dataclasses import dataclass
from pathlib import Path

import nlgen
from sb_common import CORPUS, FIXTURES

SEGMENT_KEYS = set("CObdxrkJGVSFL")
OPTIONAL = set("xdS")


@dataclass
class Case:
    name: str
    data: bytes
    must_fail: bool = True


def header_end(data: bytes) -> int:
    pos = 0
    for _ in range(10):
        pos = data.index(b"\n", pos) + 1
    return pos


def text_segment_starts(data: bytes) -> list[tuple[int, str]]:
    """(offset, key) of every segment of a text .nl (lines after the header starting with a segment key)."""
    out = []
    pos = header_end(data)
    while pos < len(data):
        e = data.find(b"\n", pos)
        e = len(data) if e < 0 else e
        c = chr(data[pos]) if pos < e else ""
        if c in SEGMENT_KEYS:
            out.append((pos, c))
        pos = e + 1
    return out


def truncations(name: str, data: bytes, starts: list[tuple[int, str]]) -> list[Case]:
    cases = []
    hdr = header_end(data)
    for k in range(2, 10):   # inside the header
        cut = 0
        for _ in range(k):
            cut = data.index(b"\n", cut) + 1
        cases.append(Case(f"{name}-cut-header-{k}", data[:cut]))
    cases.append(Case(f"{name}-cut-after-header", data[:hdr]))
    for i, (off, key) in enumerate(starts):
        rest = {k for _, k in starts[i:]}
        if rest <= OPTIONAL:   # only optional segments follow: the prefix is a valid file
            continue
        cases.append(Case(f"{name}-cut-before-{key}@{off}", data[:off]))
    return cases


def with_header_line(data: bytes, lineno: int, new: str) -> bytes:
    lines = data.split(b"\n", 10)
    lines[lineno - 1] = new.encode()
    return b"\n".join(lines)


def header_numbers(data: bytes, lineno: int) -> list[int]:
    line = data.split(b"\n", 10)[lineno - 1].decode()
    return [int(v) for v in line.split("#")[0].split()]


def count_mutations(name: str, data: bytes) -> list[Case]:
    out = []
    l2 = header_numbers(data, 2)
    for idx, label in ((0, "n"), (1, "m"), (2, "nobj")):
        for delta in (1, -1):
            v = list(l2)
            v[idx] += delta
            if v[idx] < 0:
                continue
            out.append(Case(f"{name}-{label}{delta:+d}", with_header_line(data, 2, " " + " ".join(map(str, v)))))
    v = list(l2)
    v[0] = 2_000_000_000
    out.append(Case(f"{name}-n-huge", with_header_line(data, 2, " " + " ".join(map(str, v)))))
    v = list(l2)
    v[1] = -3
    out.append(Case(f"{name}-m-negative", with_header_line(data, 2, " " + " ".join(map(str, v)))))
    l8 = header_numbers(data, 8)
    for idx, label in ((0, "nzc"), (1, "nzo")):
        v = list(l8)
        v[idx] += 1
        out.append(Case(f"{name}-{label}+1", with_header_line(data, 8, " " + " ".join(map(str, v)))))
    l10 = header_numbers(data, 10)
    v = list(l10)
    v[0] += 1
    out.append(Case(f"{name}-ncommon+1", with_header_line(data, 10, " " + " ".join(map(str, v)))))
    # two integer variables: a valid file, which the driver relaxes with a warning
    out.append(Case(f"{name}-integer-vars", with_header_line(data, 7, " 0 2 0 0 0"), must_fail=False))
    out.append(Case(f"{name}-integer-vars-too-many", with_header_line(data, 7, f" 0 {l2[0] + 1} 0 0 0")))
    out.append(Case(f"{name}-imported-funcs", with_header_line(data, 6, " 0 1 0 1")))
    out.append(Case(f"{name}-logical-cons", with_header_line(data, 2, " " + " ".join(map(str, l2[:5] + [0] * (5 - len(l2[:5])) + [1])))))
    out.append(Case(f"{name}-complementarity", with_header_line(data, 3, " 1 1 2 0 0 0")))
    out.append(Case(f"{name}-header-line-short", with_header_line(data, 8, " 7")))
    out.append(Case(f"{name}-bad-first-line", b"x" + data[1:]))
    return out


def text_body_mutations(name: str, data: bytes) -> list[Case]:
    s = data.decode()
    hdr = header_end(data)
    head, body = s[:hdr], s[hdr:]
    out = []

    def sub(label, pattern, repl, count=1):
        new, k = re.subn(pattern, repl, body, count=count, flags=re.M)
        if k:
            out.append(Case(f"{name}-{label}", (head + new).encode()))

    sub("unknown-op", r"^o2$", "o99")
    sub("rem-op", r"^o2$", "o4")
    sub("if-op", r"^o2$", "o35")
    sub("var-out-of-range", r"^v0$", "v99999")
    sub("bad-number", r"^n(-?[0-9.]+)$", r"n\g<1>.5.5")
    sub("nan-number", r"^n(-?[0-9.]+)$", "nnan")
    sub("unknown-segment", r"^C0$", "Z0")
    sub("dup-C", r"^C1$", "C0")
    sub("J-count+1", r"^J0 (\d+)$", lambda mo: f"J0 {int(mo.group(1)) + 1}")
    sub("k-entry-wrong", r"^(k\d+\n)(\d+)$", lambda mo: f"{mo.group(1)}{int(mo.group(2)) + 1}")
    sub("bound-code-9", r"^(b\n)\d", r"\g<1>9")
    sub("compl-code", r"^(r\n)\d[^\n]*", r"\g<1>5 1 1")
    if "\nb\n" in body:   # the whole tail from the b segment on, twice
        b0 = body.index("\nb\n") + 1
        out.append(Case(f"{name}-b-twice", (head + body + body[b0:]).encode()))
    sub("sumlist-count-0", r"^(o54\n)\d+", r"\g<1>0")
    sub("trailing-junk", r"^(C0)$", r"\1 junk")
    return out


def cases(rng_seed: int = 7) -> list[Case]:
    rng = random.Random(rng_seed)
    out: list[Case] = []
    # nlgen coverage problem: exact segment offsets in both formats
    import tempfile
    with tempfile.TemporaryDirectory() as d:
        for binary in (False, True):
            p = Path(d) / f"cov{int(binary)}.nl"
            offs = nlgen.write(nlgen.coverage_spec(), p, binary=binary)
            data = p.read_bytes()
            keys = []
            for o in offs:
                keys.append(chr(data[o]))
            tag = "covbin" if binary else "covtxt"
            out += truncations(tag, data, list(zip(offs, keys)))
            out += count_mutations(tag, data)
            for _ in range(25):
                cut = rng.randrange(header_end(data), len(data))
                out.append(Case(f"{tag}-randcut-{cut}", data[:cut], must_fail=binary))
            if not binary:
                out += text_body_mutations(tag, data)
    # modelgen-written fixtures and AMPL-written corpus files
    texts = [FIXTURES / "hs071.nl", FIXTURES / "hs077.nl", CORPUS / "hs114.nl", CORPUS / "hs085.nl", CORPUS / "lakes.nl"]
    for f in texts:
        if not f.exists():
            continue
        data = f.read_bytes()
        tag = f.stem
        out += truncations(tag, data, text_segment_starts(data))
        out += count_mutations(tag, data)
        out += text_body_mutations(tag, data)
    for f in [FIXTURES / "hs071_bin.nl", FIXTURES / "hs080_bin.nl", CORPUS / "binary" / "expfitc.nl"]:
        if not f.exists():
            continue
        data = f.read_bytes()
        tag = f.stem
        out += count_mutations(tag, data)
        for _ in range(30):
            cut = rng.randrange(0, len(data))
            out.append(Case(f"{tag}-randcut-{cut}", data[:cut]))
        # flip random body bytes (may or may not stay valid: only a clean exit is required)
        for k in range(15):
            b = bytearray(data)
            for _ in range(3):
                i = rng.randrange(header_end(data), len(b))
                b[i] = rng.randrange(256)
            out.append(Case(f"{tag}-flip-{k}", bytes(b), must_fail=False))
    # random bytes, alone and after valid headers
    hdr_t = (FIXTURES / "hs071.nl").read_bytes()
    hdr_b = (FIXTURES / "hs071_bin.nl").read_bytes()
    for k in range(20):
        junk = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 3000)))
        out.append(Case(f"random-{k}", junk))
        out.append(Case(f"random-after-text-header-{k}", hdr_t[:header_end(hdr_t)] + junk))
        out.append(Case(f"random-after-binary-header-{k}", hdr_b[:header_end(hdr_b)] + junk))
    out.append(Case("empty", b""))
    out.append(Case("only-g", b"g"))
    return out
