#!/usr/bin/python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Emulated instruments for the device back-ends' end-to-end tests: runs a
command under umockdev (LD_PRELOAD) with one live device, served by code
through UMockdev.IoctlBase, so the real libusb and hidapi run unmodified.

  fakedev.py usb    [--frames N] [--gap K:L] [--corrupt K,...] [--sync-tail K,...]
                    [--per-transfer N] [--stall K] [--unplug K] [--silent]
                    [--log FILE] -- COMMAND...
  fakedev.py hidraw|hidusb --layout A|B|C --counts FILE [--unplug K]
                    [--log FILE] -- COMMAND...
  fakedev.py enumerate -- COMMAND...    (both devices present, no traffic)

Needs Debian's python3-gi, gir1.2-umockdev-1.0 and umockdev; run with
/usr/bin/python3 (a pyenv python has no gi)."""
import argparse
import errno
import json
import os
import struct
import subprocess
import sys
import threading
import time

import gi

gi.require_version("UMockdev", "1.0")
from gi.repository import UMockdev  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fixtures  # noqa: E402

# usbdevfs ioctls (linux/usbdevice_fs.h, x86_64)
SUBMITURB, REAPURB, REAPURBNDELAY, DISCARDURB = 0x8038550A, 0x4008550C, 0x4008550D, 0x550B
CLAIM, RELEASE, GETCAPS, CLEAR_HALT, RESET = 0x8004550F, 0x80045510, 0x8004551A, 0x80045515, 0x5514
SETINTF, SETCONF, GETDRIVER = 0x80085504, 0x80045505, 0x41045508
IOCTL, DISCONNECT_CLAIM = 0xC0105512, 0x8108551B
URB_SIZE, T_INTR, T_CTRL, T_BULK = 56, 1, 2, 3
HIDIOCGRDESCSIZE, HIDIOCGRDESC, HIDIOCGRAWINFO = 0x80044801, 0x90044802, 0x80084803


def string_descriptor(index, product, serial):
    """GET_DESCRIPTOR(STRING): index 0 the language list (US English), then
    the device descriptor's iManufacturer 1, iProduct 2, iSerialNumber 3."""
    if index == 0:
        return bytes([4, 3, 0x09, 0x04])
    text = {1: "fluxcal test", 2: product, 3: serial}.get(index, "").encode("utf-16-le")
    return bytes([2 + len(text), 3]) + text


class Urb:
    def __init__(self, data, buf, kind, ep, length):
        self.data, self.buf, self.kind, self.ep, self.length = data, buf, kind, ep, length


class UsbFs:
    """usbdevfs: URBs submitted, completed by the model, reaped. Override
    control() (None: STALL) and in_data(ep, length) (None: not yet)."""

    def __init__(self, log):
        self.lock = threading.Lock()
        self.pending, self.completed = [], []
        self.log = log
        self.log.setdefault("max_in_flight", 0)
        self.gone = False

    def control(self, request_type, request, value, index, length, data):
        return None

    def in_data(self, ep, length):
        return None

    def finish(self, u, status, payload, actual=None):
        if payload:
            u.buf.update(8 if u.kind == T_CTRL else 0, payload)
        u.data.update(4, struct.pack("<i", status))
        u.data.update(28, struct.pack("<i", len(payload) if actual is None else actual))
        self.pending.remove(u)
        self.completed.append(u)

    def complete_pending(self):
        for u in list(self.pending):
            if u.kind in (T_BULK, T_INTR) and u.ep & 0x80:
                result = self.in_data(u)
                if result is not None:
                    status, payload = result
                    self.finish(u, status, payload[:u.length])

    def handle_ioctl(self, handler, client):
        request, arg = client.get_request(), client.get_arg()
        with self.lock:
            if self.gone and request not in (REAPURB, REAPURBNDELAY, DISCARDURB, RELEASE):
                client.complete(-1, errno.ENODEV)
                return True
            if request == SUBMITURB:
                data = arg.resolve(0, URB_SIZE)
                raw = bytes(data.retrieve())
                kind, ep = raw[0], raw[1]
                length = struct.unpack_from("<i", raw, 24)[0]
                buf = data.resolve(16, length) if length else None
                u = Urb(data, buf, kind, ep, length)
                self.pending.append(u)
                in_flight = sum(1 for p in self.pending if p.kind == T_BULK)
                self.log["max_in_flight"] = max(self.log["max_in_flight"], in_flight)
                if kind == T_CTRL:
                    setup = bytes(buf.retrieve())
                    rt, rq, value, index, wlen = struct.unpack_from("<BBHHH", setup, 0)
                    out = setup[8:8 + wlen] if not rt & 0x80 else b""
                    reply = self.control(rt, rq, value, index, wlen, out)
                    if reply is None:
                        self.finish(u, -errno.EPIPE, b"")
                    elif rt & 0x80:
                        self.finish(u, 0, reply[:wlen])
                    else:
                        self.finish(u, 0, b"", actual=wlen)
                elif not ep & 0x80:
                    self.finish(u, 0, b"", actual=length)
                client.complete(0, 0)
                return True
            if request in (REAPURB, REAPURBNDELAY):
                self.complete_pending()
                if not self.completed:
                    client.complete(-1, errno.ENODEV if self.gone and not self.pending
                                    else errno.EAGAIN)
                    return True
                u = self.completed.pop(0)
                arg.resolve(0, 8).set_ptr(0, u.data)
                client.complete(0, 0)
                return True
            if request == DISCARDURB:
                address = struct.unpack("<Q", bytes(arg.retrieve())[:8])[0]
                for u in self.pending:
                    if u.data.client_addr == address:
                        self.finish(u, -errno.ENOENT, b"", actual=0)
                        client.complete(0, 0)
                        return True
                client.complete(-1, errno.EINVAL)
                return True
            if request == GETCAPS:
                arg.resolve(0, 4).update(0, struct.pack("<I", 0x0F))
                client.complete(0, 0)
                return True
            if request == CLEAR_HALT:
                self.log["clear_halt"] = self.log.get("clear_halt", 0) + 1
                client.complete(0, 0)
                return True
            if request in (CLAIM, RELEASE, RESET, SETINTF, SETCONF, DISCONNECT_CLAIM):
                client.complete(0, 0)
                return True
            if request == GETDRIVER:
                client.complete(-1, errno.ENODATA)
                return True
            client.complete(-1, errno.ENOTTY)
            return True


class Streamer(UsbFs):
    """The fluxcal USB protocol instrument (docs/usb-protocol.md)."""

    def __init__(self, args, log):
        super().__init__(log)
        self.args = args
        self.streaming = False
        self.k = 0          # frames produced
        self.sequence = 0
        self.stalled = False
        self.rate_mhz = 1_000_000
        self.log["frames_sent"] = 0
        gap_at, gap_len = (int(v) for v in args.gap.split(":")) if args.gap else (-1, 0)
        self.gap_at, self.gap_len = gap_at, gap_len

    def control(self, rt, rq, value, index, length, data):
        self.log.setdefault("control", []).append([rt, rq, value, index, data.hex()])
        if (rt, rq) == (0xC1, 0x01):
            return struct.pack("<BBHI", 1, 1, 40, self.rate_mhz)
        if (rt, rq) == (0x41, 0x02):
            self.streaming = True
            return b""
        if (rt, rq) == (0x41, 0x03):
            self.streaming = False
            return b""
        if (rt, rq) == (0x41, 0x04) and len(data) == 4:
            self.rate_mhz = struct.unpack("<I", data)[0]
            return b""
        if (rt, rq) == (0x80, 6) and value >> 8 == 3:
            return string_descriptor(value & 0xFF, "Fake Fluxgate", "FAKE0001")
        return None

    def in_data(self, u):
        a = self.args
        if u.ep != 0x81 or not self.streaming or self.args.silent:
            return None
        if a.unplug is not None and self.k >= a.unplug:
            self.gone = True
            return (-errno.ENODEV, b"")
        if a.stall is not None and self.k >= a.stall and not self.stalled:
            self.stalled = True
            return (-errno.EPIPE, b"")
        if self.k >= a.frames:
            return None
        room = min(u.length // 40, a.frames - self.k, a.per_transfer or u.length // 40)
        if a.unplug is not None:
            room = min(room, a.unplug - self.k)
        out = []
        for _ in range(room):
            if self.k == self.gap_at:
                self.sequence += self.gap_len
            out.append(fixtures.usb_frame(self.sequence, self.k,
                                          corrupt=a.corrupt is not None and self.k in a.corrupt,
                                          sync_tail=a.sync_tail is not None and
                                          self.k in a.sync_tail,
                                          over_range=a.over_range is not None and
                                          self.k in a.over_range))
            self.sequence += 1
            self.k += 1
        self.log["frames_sent"] = self.k
        return (0, b"".join(out))


class HidModel:
    def __init__(self, args, log):
        self.layout = args.layout
        with open(args.counts) as f:
            self.counts = [tuple(row) for row in json.load(f)]
        self.k = 0
        self.feature = fixtures.hid_feature(self.layout)
        self.log = log
        self.log["feature_writes"] = []
        self.unplug = args.unplug
        self.junk = list(args.junk or [])
        self.gone = False

    def next_report(self):
        # As a HID sensor does: no input reports until the host sets the
        # Reporting State to "all events" and the Power State to D0.
        if self.feature[1:3] != b"\x01\x01":
            return None
        if self.unplug is not None and self.k >= self.unplug:
            self.gone = True
            return None
        if self.k >= len(self.counts):
            return None
        if self.junk and self.junk[0][0] == self.k:
            return self.junk.pop(0)[1]
        r = fixtures.hid_report(self.layout, self.counts[self.k], self.k)
        self.k += 1
        self.log["reports_sent"] = self.k
        return r

    def set_feature(self, data):
        self.log["feature_writes"].append(data.hex())
        self.feature = bytes(data)


class HidUsb(UsbFs):
    def __init__(self, model, log):
        super().__init__(log)
        self.m = model
        self.rdesc = fixtures.hid_descriptor(model.layout)

    def control(self, rt, rq, value, index, length, data):
        if (rt, rq) == (0x80, 6) and value >> 8 == 3:
            return string_descriptor(value & 0xFF, "Fake HID Magnetometer", "FAKE0002")
        if (rt, rq, value) == (0x81, 6, 0x2200):
            return self.rdesc
        if (rt, rq) == (0xA1, 0x01) and value >> 8 == 3:
            return self.m.feature
        if (rt, rq) == (0x21, 0x09) and value >> 8 == 3:
            self.m.set_feature(data)
            return b""
        if (rt, rq) == (0x21, 0x0A):
            return b""
        return None

    def in_data(self, u):
        if u.ep != 0x81:
            return None
        if self.gone:
            return (-errno.ENODEV, b"")
        # A sensor reports at its interval (here at most 5 ms, to keep the
        # tests short); hidapi-libusb keeps only the newest 30 reports the
        # program has not read yet, so a flood would lose the first ones.
        interval_ms = struct.unpack_from("<I", self.m.feature, 3)[0]
        time.sleep(min(max(interval_ms, 1), 5) / 1000.0)
        r = self.m.next_report()
        if self.m.gone:
            self.gone = True
            return (-errno.ENODEV, b"")
        return None if r is None else (0, r)


class HidRaw:
    def __init__(self, model, log):
        self.m = model
        self.rdesc = fixtures.hid_descriptor(model.layout)

    def handle_ioctl(self, handler, client):
        request, arg = client.get_request(), client.get_arg()
        if self.m.gone:
            client.complete(-1, errno.ENODEV)
            return True
        if request == HIDIOCGRDESCSIZE:
            arg.resolve(0, 4).update(0, struct.pack("<I", len(self.rdesc)))
        elif request == HIDIOCGRDESC:
            arg.resolve(0, 4100).update(4, self.rdesc)
        elif request == HIDIOCGRAWINFO:
            arg.resolve(0, 8).update(0, struct.pack("<Ihh", 3, fixtures.HID_VID,
                                                    fixtures.HID_PID))
        else:
            nr, size, kind = request & 0xFF, (request >> 16) & 0x3FFF, (request >> 8) & 0xFF
            if kind == ord("H") and nr == 0x07:  # HIDIOCGFEATURE
                d = arg.resolve(0, size)
                n = min(size, len(self.m.feature))
                d.update(0, self.m.feature[:n])
                client.complete(n, 0)
                return True
            if kind == ord("H") and nr == 0x06:  # HIDIOCSFEATURE
                self.m.set_feature(bytes(arg.resolve(0, size).retrieve()))
                client.complete(size, 0)
                return True
            client.complete(-1, errno.ENOTTY)
            return True
        client.complete(0, 0)
        return True

    def handle_read(self, handler, client):
        arg = client.get_arg()
        want = len(bytes(arg.retrieve()))
        r = self.m.next_report()
        if r is None:
            client.complete(-1, errno.ENODEV if self.m.gone else errno.EAGAIN)
            return True
        arg.update(0, r[:want])
        client.complete(min(want, len(r)), 0)
        return True


def main():
    p = argparse.ArgumentParser()
    p.add_argument("mode", choices=["usb", "hidraw", "hidusb", "enumerate"])
    p.add_argument("--frames", type=int, default=1000)
    p.add_argument("--gap", help="K:L: skip L sequence numbers before frame K")
    p.add_argument("--corrupt", type=lambda s: {int(v) for v in s.split(",")})
    p.add_argument("--sync-tail", type=lambda s: {int(v) for v in s.split(",")},
                   help="K,...: frames damaged so that their last byte is the first sync byte")
    p.add_argument("--per-transfer", type=int, help="frames per bulk transfer, at most")
    p.add_argument("--over-range", type=lambda s: {int(v) for v in s.split(",")},
                   help="frames K,... flagged over range")
    p.add_argument("--stall", type=int)
    p.add_argument("--unplug", type=int)
    p.add_argument("--silent", action="store_true", help="never send a frame")
    p.add_argument("--layout", default="A")
    p.add_argument("--counts")
    p.add_argument("--junk", type=lambda s: [(int(k), bytes.fromhex(h)) for k, h in
                                             (item.split(":") for item in s.split(","))],
                   help="K:HEX,...: before reading K, send these bytes as a report")
    p.add_argument("--log")
    if "--" not in sys.argv:
        p.error("give the command to run after --")
    split = sys.argv.index("--")
    a = p.parse_args(sys.argv[1:split])
    command = sys.argv[split + 1:]
    log = {}
    tb = UMockdev.Testbed.new()
    handler = UMockdev.IoctlBase()
    if a.mode == "usb":
        tb.add_from_string(fixtures.usb_umockdev())
        sim = Streamer(a, log)
        handler.connect("handle-ioctl", sim.handle_ioctl)
        tb.attach_ioctl("/dev/bus/usb/%03d/%03d" % (fixtures.USB_BUS, fixtures.USB_DEV), handler)
    elif a.mode == "enumerate":
        tb.add_from_string(fixtures.usb_umockdev(root=False) + fixtures.hid_umockdev("A"))
    else:
        tb.add_from_string(fixtures.hid_umockdev(a.layout))
        model = HidModel(a, log)
        if a.mode == "hidraw":
            sim = HidRaw(model, log)
            handler.connect("handle-ioctl", sim.handle_ioctl)
            handler.connect("handle-read", sim.handle_read)
            tb.attach_ioctl("/dev/hidraw0", handler)
        else:
            sim = HidUsb(model, log)
            handler.connect("handle-ioctl", sim.handle_ioctl)
            tb.attach_ioctl("/dev/bus/usb/%03d/%03d" % (fixtures.HID_BUS, fixtures.HID_DEV),
                            handler)
    env = dict(os.environ, UMOCKDEV_DIR=tb.get_root_dir())
    preload = env.get("LD_PRELOAD", "")
    env["LD_PRELOAD"] = (preload + ":" if preload else "") + "libumockdev-preload.so.0"
    rc = subprocess.run(command, env=env).returncode
    if a.log:
        with open(a.log, "w") as f:
            json.dump(log, f)
    sys.exit(rc)


if __name__ == "__main__":
    main()
