#!/usr/bin/env python3
"""Extracts the TCP payload stream of one direction from a pcapng capture (standard library only).

    extract_payloads.py CAPTURE.pcapng OUT.bin [--src-port 2112] [--dst-port N] [--list]
                        [--times OUT.csv]

Reads every Enhanced/Simple Packet Block of Ethernet (optionally 802.1Q-tagged) IPv4/IPv6 TCP
traffic, keeps the segments whose source port is --src-port (default 2112: SICK device -> host
in CoLa-B), orders them by TCP sequence number, drops retransmitted bytes and writes the
reassembled byte stream to OUT.bin. --list prints one line per kept segment (time, seq, length);
--times writes "stream_offset,length,capture_time_ns" per segment (capture time in ns since the
epoch, from the interface's if_tsresol).
"""
import argparse
import struct
import sys


def blocks(data):
    """Yields (block_type, body, endian) for every pcapng block."""
    off = 0
    endian = "<"
    while off + 12 <= len(data):
        btype_le = struct.unpack_from("<I", data, off)[0]
        if btype_le == 0x0A0D0D0A:  # section header: byte-order magic decides the endianness
            magic = data[off + 8:off + 12]
            endian = "<" if magic == b"\x4d\x3c\x2b\x1a" else ">"
        btype, blen = struct.unpack_from(endian + "II", data, off)
        if blen < 12 or off + blen > len(data):
            raise ValueError(f"bad block length {blen} at offset {off}")
        yield btype, data[off + 8:off + blen - 4], endian
        off += blen


def tsresol_ns(body, e):
    """Nanoseconds per timestamp unit as (num, den) of an interface block (default 1 us)."""
    off = 8
    while off + 4 <= len(body):
        code, length = struct.unpack_from(e + "HH", body, off)
        if code == 0:
            break
        if code == 9 and length == 1:
            v = body[off + 4]
            return (10 ** 9, 2 ** (v & 0x7F) if v & 0x80 else 10 ** v)
        off += 4 + (length + 3) // 4 * 4
    return (10 ** 9, 10 ** 6)


def packets(data):
    """Yields (interface_linktype, timestamp_ns, captured_bytes)."""
    ifaces = []
    for btype, body, e in blocks(data):
        if btype == 0x0A0D0D0A:
            ifaces = []
        elif btype == 1:  # interface description
            ifaces.append((struct.unpack_from(e + "H", body, 0)[0], tsresol_ns(body, e)))
        elif btype == 6:  # enhanced packet
            iface, ts_hi, ts_lo, caplen, _origlen = struct.unpack_from(e + "IIIII", body, 0)
            linktype, (num, den) = ifaces[iface]
            yield linktype, ((ts_hi << 32) | ts_lo) * num // den, body[20:20 + caplen]
        elif btype == 3:  # simple packet
            origlen = struct.unpack_from(e + "I", body, 0)[0]
            yield ifaces[0][0], 0, body[4:4 + origlen]


def tcp_segment(linktype, frame):
    """(src_port, dst_port, seq, payload) of an Ethernet/IP/TCP frame, or None."""
    if linktype != 1:  # LINKTYPE_ETHERNET only
        return None
    off = 12
    ethertype = struct.unpack_from(">H", frame, off)[0]
    off += 2
    while ethertype in (0x8100, 0x88A8):  # VLAN tags
        ethertype = struct.unpack_from(">H", frame, off + 2)[0]
        off += 4
    if ethertype == 0x0800:
        ihl = (frame[off] & 0x0F) * 4
        proto = frame[off + 9]
        total = struct.unpack_from(">H", frame, off + 2)[0]
        ip_end = off + total
        off += ihl
    elif ethertype == 0x86DD:
        plen = struct.unpack_from(">H", frame, off + 4)[0]
        proto = frame[off + 6]
        ip_end = off + 40 + plen
        off += 40
    else:
        return None
    if proto != 6:
        return None
    sport, dport, seq = struct.unpack_from(">HHI", frame, off)
    doff = (frame[off + 12] >> 4) * 4
    return sport, dport, seq, bytes(frame[off + doff:min(ip_end, len(frame))])


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("capture")
    p.add_argument("out")
    p.add_argument("--src-port", type=int, default=2112)
    p.add_argument("--dst-port", type=int, default=None)
    p.add_argument("--list", action="store_true")
    p.add_argument("--times", default=None)
    a = p.parse_args()
    with open(a.capture, "rb") as f:
        data = f.read()
    segs = []
    for linktype, ts, frame in packets(data):
        s = tcp_segment(linktype, frame)
        if s is None or s[0] != a.src_port or (a.dst_port is not None and s[1] != a.dst_port):
            continue
        if s[3]:
            segs.append((ts, s[2], s[3]))
    if not segs:
        sys.exit("no TCP payload with that source port")
    base = segs[0][1]
    out = bytearray()
    times = []
    # Order by sequence number relative to the first segment (mod 2^32), skip bytes already had.
    for ts, seq, payload in sorted(segs, key=lambda s: (s[1] - base) & 0xFFFFFFFF):
        rel = (seq - base) & 0xFFFFFFFF
        if a.list:
            print(f"{ts} seq+{rel} len {len(payload)}")
        if rel > len(out):
            sys.exit(f"gap in the stream at relative seq {len(out)} (next segment at {rel})")
        new = payload[len(out) - rel:]
        if new:
            times.append((len(out), len(new), ts))
        out += new
    if a.times:
        with open(a.times, "w") as f:
            f.write("stream_offset,length,capture_time_ns\n")
            for off, n, ts in times:
                f.write(f"{off},{n},{ts}\n")
    with open(a.out, "wb") as f:
        f.write(out)
    print(f"{len(segs)} segments, {len(out)} bytes -> {a.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
