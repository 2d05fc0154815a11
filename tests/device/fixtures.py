# SPDX-License-Identifier: GPL-3.0-or-later
"""The emulated devices, generated from first principles (no recordings):
umockdev device descriptions (sysfs + USB descriptors), the fluxcal USB
protocol's frames (docs/usb-protocol.md), and HID Sensor report descriptors
and input reports for two different layouts."""
import math
import random
import struct
import zlib

USB_VID, USB_PID, USB_BUS, USB_DEV = 0x1209, 0x0001, 1, 5
HID_VID, HID_PID, HID_BUS, HID_DEV = 0x1209, 0x0002, 1, 7
USB_SYSFS = "/devices/pci0000:00/0000:00:14.0/usb1/1-1"
HID_SYSFS = "/devices/pci0000:00/0000:00:14.0/usb1/1-2"


def device_descriptor(vid, pid):
    return struct.pack("<BBHBBBBHHHBBBB", 18, 1, 0x0200, 0, 0, 0, 64, vid, pid, 0x0100, 1, 2, 3, 1)


def configuration(body, interfaces=1):
    return struct.pack("<BBHBBBBB", 9, 2, 9 + len(body), interfaces, 1, 0, 0x80, 50) + body


def endpoint(address, kind, size, interval=0):
    return struct.pack("<BBBBHB", 7, 5, address, kind, size, interval)


def usb_device_node(path, bus, dev, vid, pid, descriptors, product, serial):
    hexd = descriptors.hex().upper()
    return f"""P: {path}
N: bus/usb/{bus:03d}/{dev:03d}={hexd}
E: DEVNAME=/dev/bus/usb/{bus:03d}/{dev:03d}
E: DEVTYPE=usb_device
E: DRIVER=usb
E: PRODUCT={vid:x}/{pid:x}/100
E: TYPE=0/0/0
E: BUSNUM={bus:03d}
E: DEVNUM={dev:03d}
E: MAJOR=189
E: MINOR={(bus - 1) * 128 + dev - 1}
E: SUBSYSTEM=usb
A: authorized=1
A: bConfigurationValue=1
A: bDeviceClass=00
A: bNumConfigurations=1
A: bNumInterfaces= 1
A: bcdDevice=0100
A: busnum={bus}
A: devnum={dev}
A: devpath={path[-1]}
A: idProduct={pid:04x}
A: idVendor={vid:04x}
A: manufacturer=fluxcal test
A: product={product}
A: serial={serial}
A: speed=480
A: version= 2.00
H: descriptors={hexd}
A: dev=189:{(bus - 1) * 128 + dev - 1}

"""


ROOT = """P: /devices/pci0000:00/0000:00:14.0/usb1
E: DEVTYPE=usb_device
E: DRIVER=usb
E: SUBSYSTEM=usb
E: BUSNUM=001
E: DEVNUM=001
A: busnum=1
A: devnum=1
A: speed=480

P: /devices/pci0000:00/0000:00:14.0
E: DRIVER=xhci_hcd
E: SUBSYSTEM=pci

"""

# --- the USB streaming instrument -------------------------------------------


def usb_umockdev(root=True):
    interface = struct.pack("<BBBBBBBBB", 9, 4, 0, 0, 1, 0xFF, 0x46, 0x01, 0)
    body = interface + endpoint(0x81, 2, 512)
    return usb_device_node(USB_SYSFS, USB_BUS, USB_DEV, USB_VID, USB_PID,
                           device_descriptor(USB_VID, USB_PID) + configuration(body),
                           "Fake Fluxgate", "FAKE0001") + (ROOT if root else "")


def crc32_reference(data):
    """Bit by bit, as the protocol document defines it (not zlib's tables)."""
    crc = 0xFFFFFFFF
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = (crc >> 1) ^ (0xEDB88320 if crc & 1 else 0)
    return crc ^ 0xFFFFFFFF


USB_SCALE = 0.5  # nT per count, exact in binary


def usb_counts(k):
    """The counts of frame k: exact, so that every row can be checked."""
    return 1000 + k, -2000 - 3 * k, 300000 - 7 * k


def usb_frame(sequence, k, with_reference=True, corrupt=False, sync_tail=False, over_range=False):
    x, y, z = usb_counts(k)
    flags = (1 if with_reference else 0) | (2 if over_range else 0)
    reference = 50_000_000 + k if with_reference else 0
    body = struct.pack("<2sBBIQiiifI", b"FX", 1, flags, sequence & 0xFFFFFFFF, 100 * k, x, y, z,
                       USB_SCALE, reference)
    crc = crc32_reference(body) if k < 64 else zlib.crc32(body)
    if corrupt:
        crc ^= 0x00010000
    if sync_tail:  # a damaged CRC whose last byte reads as the start of "FX"
        crc = (crc & 0x00FFFFFF | 0x46000000) ^ (0x00010000 if crc >> 24 == 0x46 else 0)
    return body + struct.pack("<I", crc)


def usb_row(k, over_range=0):
    """The row acquire writes for frame k: t, bx, by, bz, ref, over_range."""
    x, y, z = usb_counts(k)
    return (100 * k / 1e6, x * USB_SCALE, y * USB_SCALE, z * USB_SCALE, (50_000_000 + k) / 1e3,
            float(over_range))


# --- the HID Sensor magnetometer --------------------------------------------


def item(tag, value, size=None):
    if size is None:
        size = 1 if -128 <= value <= 255 else 2 if -32768 <= value <= 65535 else 4
    code = {0: 0, 1: 1, 2: 2, 4: 3}[size]
    if size == 0:
        return bytes([tag | code])
    return bytes([tag | code]) + (value & ((1 << (8 * size)) - 1)).to_bytes(size, "little")


def usage(v):
    return item(0x08, v, 1 if v < 256 else 2)


def selectors(prop, values, main):
    d = usage(prop) + item(0x14, 0) + item(0x24, len(values) - 1) + item(0x74, 8)
    d += item(0x94, 1) + item(0xA0, 0x02)
    for v in values:
        d += usage(v)
    return d + item(main, 0x00) + b"\xC0"


GAUSS = bytes([0x67, 0x01, 0xE1, 0xF0, 0x00])
NO_UNIT = bytes([0x65, 0x00])

# Layout A: report ID 1, X Y Z as signed 32-bit in 1e-5 G (1 nT) units,
# after a sensor-state and an event byte. Layout B: report ID 3, a 16-bit
# counter first, then Z, X, Y as signed 16-bit in milligauss (100 nT), with
# a vendor byte between Z and X; features in report ID 2. Layout C: report ID
# 4, X Y Z as unsigned 16-bit counts whose logical range 0..65535 maps onto
# the physical range -65536..65534 in 1e-5 G (2 nT per count, offset -65536
# nT), without a Unit item (Gauss, HUTRR39's default); features in report 5.
LAYOUTS = {
    "A": {"input_id": 1, "feature_id": 1, "bits": 32, "exponent": -5, "order": "xyz",
          "nT_per_count": 1.0, "offset_nT": 0.0},
    "B": {"input_id": 3, "feature_id": 2, "bits": 16, "exponent": -3, "order": "zxy",
          "nT_per_count": 100.0, "offset_nT": 0.0},
    "C": {"input_id": 4, "feature_id": 5, "bits": 16, "exponent": -5, "order": "xyz",
          "nT_per_count": 2.0, "offset_nT": -65536.0},
}
FLUX = {"x": 0x0485, "y": 0x0486, "z": 0x0487}


def hid_descriptor(layout):
    L = LAYOUTS[layout]
    d = item(0x04, 0x20) + usage(0x83) + item(0xA0, 0x00)
    d += item(0x84, L["feature_id"])
    d += selectors(0x0316, range(0x0840, 0x0846), 0xB0)
    d += selectors(0x0319, range(0x0850, 0x0856), 0xB0)
    d += usage(0x030E) + item(0x14, 0) + item(0x24, 0x7FFFFFFF, 4) + item(0x74, 32)
    d += item(0x94, 1) + NO_UNIT + item(0x54, 0) + item(0xB0, 0x02)
    d += item(0x84, L["input_id"])
    half = 1 << (L["bits"] - 1)
    exponent = item(0x54, L["exponent"] & 0xF)
    if layout == "C":
        d += usage(FLUX["x"]) + usage(FLUX["y"]) + usage(FLUX["z"])
        d += item(0x14, 0) + item(0x24, 0xFFFF, 4) + item(0x34, -65536, 4)
        d += item(0x44, 65534, 4) + item(0x74, 16) + item(0x94, 3) + exponent + item(0x80, 0x02)
    elif layout == "A":
        d += selectors(0x0201, range(0x0800, 0x0807), 0x80)
        d += selectors(0x0202, range(0x0810, 0x0821), 0x80)
        d += usage(FLUX["x"]) + usage(FLUX["y"]) + usage(FLUX["z"])
        d += item(0x14, -half, 4) + item(0x24, half - 1, 4) + item(0x74, L["bits"])
        d += item(0x94, 3) + GAUSS + exponent + item(0x80, 0x02)
    else:
        d += item(0x04, 0xFF00, 2)  # a vendor counter before the flux fields
        d += usage(0x01) + item(0x14, 0) + item(0x24, 0xFFFF, 4) + item(0x74, 16)
        d += item(0x94, 1) + item(0x80, 0x02)
        d += item(0x04, 0x20)
        d += usage(FLUX["z"]) + item(0x14, -half, 2) + item(0x24, half - 1, 2)
        d += item(0x74, 16) + item(0x94, 1) + GAUSS + exponent + item(0x80, 0x02)
        d += item(0x74, 8) + item(0x94, 1) + item(0x80, 0x03)  # constant padding byte
        d += usage(FLUX["x"]) + usage(FLUX["y"]) + item(0x94, 2) + item(0x74, 16)
        d += item(0x80, 0x02)
    return d + b"\xC0"


def hid_feature(layout):
    """The feature report as the device holds it before the host sets it:
    no events, D4 power off, 100 ms."""
    return bytes([LAYOUTS[layout]["feature_id"], 0, 4]) + struct.pack("<I", 100)


def hid_report(layout, counts, k):
    L = LAYOUTS[layout]
    x, y, z = counts
    if layout == "A":
        return struct.pack("<BBBiii", L["input_id"], 1, 3, x, y, z)
    if layout == "C":
        return struct.pack("<BHHH", L["input_id"], x, y, z)
    return struct.pack("<BHhBhh", L["input_id"], k & 0xFFFF, z, 0x5A, x, y)


def hid_umockdev(layout, root=True):
    rdesc = hid_descriptor(layout)
    interface_dir = HID_SYSFS + "/1-2:1.0"
    hid_dir = interface_dir + "/0003:%04X:%04X.0001" % (HID_VID, HID_PID)
    hid_desc = struct.pack("<BBHBBBH", 9, 0x21, 0x0111, 0, 1, 0x22, len(rdesc))
    interface = struct.pack("<BBBBBBBBB", 9, 4, 0, 0, 1, 3, 0, 0, 0)
    body = interface + hid_desc + endpoint(0x81, 3, 64, 1)
    usb = usb_device_node(HID_SYSFS, HID_BUS, HID_DEV, HID_VID, HID_PID,
                          device_descriptor(HID_VID, HID_PID) + configuration(body),
                          "Fake HID Magnetometer", "FAKE0002")
    return f"""P: {hid_dir}/hidraw/hidraw0
N: hidraw0=00
E: DEVNAME=/dev/hidraw0
E: MAJOR=240
E: MINOR=0
E: SUBSYSTEM=hidraw
A: dev=240:0
L: device=../../../0003:{HID_VID:04X}:{HID_PID:04X}.0001

P: {hid_dir}
E: DRIVER=hid-sensor-hub
E: HID_ID=0003:{HID_VID:08X}:{HID_PID:08X}
E: HID_NAME=fluxcal Fake HID Magnetometer
E: HID_PHYS=usb-0000:00:14.0-2/input0
E: HID_UNIQ=FAKE0002
E: SUBSYSTEM=hid
H: report_descriptor={rdesc.hex().upper()}

P: {interface_dir}
E: DEVTYPE=usb_interface
E: DRIVER=usbhid
E: PRODUCT={HID_VID:x}/{HID_PID:x}/100
E: INTERFACE=3/0/0
E: SUBSYSTEM=usb
A: bAlternateSetting= 0
A: bInterfaceClass=03
A: bInterfaceNumber=00
A: bInterfaceProtocol=00
A: bInterfaceSubClass=00
A: bNumEndpoints=01

""" + usb + (ROOT if root else "")


# --- a sensor with known errors, in many attitudes --------------------------

TRUTH = {"bias_nT": (120.0, -80.0, 45.0), "scale": (1.004, 0.997, 1.002),
         "nonorth_deg": (0.3, -0.2, 0.15)}
FIELD = 50000.0


def sensor_counts(n, layout, seed=7, noise=1.0):
    """n readings of a sensor with TRUTH's errors turned through random
    attitudes in FIELD, as the layout's integer counts."""
    rng = random.Random(seed)
    (bx, by, bz), (kx, ky, kz) = TRUTH["bias_nT"], TRUTH["scale"]
    a, b, g = (math.radians(v) for v in TRUTH["nonorth_deg"])
    step, offset = LAYOUTS[layout]["nT_per_count"], LAYOUTS[layout]["offset_nT"]
    out = []
    for _ in range(n):
        v = [rng.gauss(0, 1) for _ in range(3)]
        norm = math.sqrt(sum(c * c for c in v))
        t = [FIELD * c / norm + bias + rng.gauss(0, noise)
             for c, bias in zip(v, (bx, by, bz))]
        raw = (kx * t[0] + a * ky * t[1] + b * kz * t[2], ky * t[1] + g * kz * t[2], kz * t[2])
        out.append(tuple(int(round((c - offset) / step)) for c in raw))
    return out
