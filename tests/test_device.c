/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The device library's decoders, alone: the HID report-descriptor parser
 * and field access, the USB protocol's frame stream, device numbers and
 * lines. (The back-ends themselves run end to end in tests/device/.) */
#include <errno.h>
#include <locale.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>
#include <zlib.h>

#include "hid_descriptor.h"
#include "usb_frame.h"

/* --- HID ---------------------------------------------------------------- */

/* Layout A of tests/device/fixtures.py, written out by hand: report ID 1,
 * state and event bytes, then X Y Z signed 32-bit in 1e-5 G. */
static const unsigned char layout_a[] = {
    0x05, 0x20, 0x09, 0x83, 0xA1, 0x00, 0x85, 0x01,
    /* features: reporting state (0x0316, selectors 0x0840..0x0845) */
    0x0A, 0x16, 0x03, 0x15, 0x00, 0x25, 0x05, 0x75, 0x08, 0x95, 0x01, 0xA1, 0x02, 0x0A, 0x40, 0x08,
    0x0A, 0x41, 0x08, 0x0A, 0x42, 0x08, 0x0A, 0x43, 0x08, 0x0A, 0x44, 0x08, 0x0A, 0x45, 0x08, 0xB1,
    0x00, 0xC0,
    /* power state (0x0319, selectors 0x0850..0x0855) */
    0x0A, 0x19, 0x03, 0x15, 0x00, 0x25, 0x05, 0x75, 0x08, 0x95, 0x01, 0xA1, 0x02, 0x0A, 0x50, 0x08,
    0x0A, 0x51, 0x08, 0x0A, 0x52, 0x08, 0x0A, 0x53, 0x08, 0x0A, 0x54, 0x08, 0x0A, 0x55, 0x08, 0xB1,
    0x00, 0xC0,
    /* report interval, u32 */
    0x0A, 0x0E, 0x03, 0x15, 0x00, 0x27, 0xFF, 0xFF, 0xFF, 0x7F, 0x75, 0x20, 0x95, 0x01, 0xB1, 0x02,
    /* input: two bytes of state and event (as plain variables here) */
    0x0A, 0x01, 0x02, 0x0A, 0x02, 0x02, 0x15, 0x00, 0x25, 0x10, 0x75, 0x08, 0x95, 0x02, 0x81, 0x02,
    /* X Y Z */
    0x0A, 0x85, 0x04, 0x0A, 0x86, 0x04, 0x0A, 0x87, 0x04, 0x17, 0x00, 0x00, 0x00, 0x80, 0x27, 0xFF,
    0xFF, 0xFF, 0x7F, 0x75, 0x20, 0x95, 0x03, 0x67, 0x01, 0xE1, 0xF0, 0x00, 0x55, 0x0B, 0x81, 0x02,
    0xC0};

static void test_hid_layout_a(void **state)
{
    hid_magnetometer m;
    const char *why = NULL;
    int k;
    (void)state;
    assert_int_equal(hid_parse_magnetometer(layout_a, sizeof layout_a, &m, &why), 0);
    assert_true(m.uses_report_ids);
    for (k = 0; k < 3; k++) {
        assert_int_equal(m.axis[k].report_id, 1);
        assert_int_equal(m.axis[k].bit_offset, 16 + 32 * k);
        assert_int_equal(m.axis[k].bit_size, 32);
        assert_true(m.axis[k].is_signed);
        assert_true(m.axis[k].nT_per_count == 1.0);
    }
    assert_int_equal(m.input_bytes, 14);
    assert_true(m.reporting_state.present && m.power_state.present && m.report_interval.present);
    assert_int_equal(m.reporting_state.value, 1); /* 0x0841 is the second selector */
    assert_int_equal(m.power_state.value, 1);
    assert_int_equal(m.reporting_state.bit_offset, 0);
    assert_int_equal(m.power_state.bit_offset, 8);
    assert_int_equal(m.report_interval.bit_offset, 16);
    assert_int_equal(m.feature_bytes[1], 6);
}

/* Milligauss 16-bit Z, X, Y after a 16-bit vendor counter, with report IDs
 * and without feature fields: another order, size and unit. */
static void test_hid_layout_b(void **state)
{
    static const unsigned char d[] = {
        0x05, 0x20, 0x09, 0x83, 0xA1, 0x00, 0x85, 0x03, 0x06, 0x00, 0xFF, 0x09, 0x01, 0x15,
        0x00, 0x27, 0xFF, 0xFF, 0x00, 0x00, 0x75, 0x10, 0x95, 0x01, 0x81, 0x02, 0x05, 0x20,
        0x0A, 0x87, 0x04, 0x16, 0x00, 0x80, 0x26, 0xFF, 0x7F, 0x75, 0x10, 0x95, 0x01, 0x67,
        0x01, 0xE1, 0xF0, 0x00, 0x55, 0x0D, 0x81, 0x02, 0x75, 0x08, 0x95, 0x01, 0x81, 0x03,
        0x0A, 0x85, 0x04, 0x0A, 0x86, 0x04, 0x95, 0x02, 0x75, 0x10, 0x81, 0x02, 0xC0};
    hid_magnetometer m;
    const char *why = NULL;
    unsigned char report[9] = {0x34, 0x12, 0x0C, 0xFE, 0x5A, 0xF4, 0x01, 0x00, 0x80};
    int64_t v;
    (void)state;
    assert_int_equal(hid_parse_magnetometer(d, sizeof d, &m, &why), 0);
    assert_int_equal(m.axis[2].bit_offset, 16);
    assert_int_equal(m.axis[0].bit_offset, 40);
    assert_int_equal(m.axis[1].bit_offset, 56);
    assert_true(m.axis[0].nT_per_count == 100.0);
    assert_false(m.reporting_state.present);
    assert_int_equal(hid_field_get(&m.axis[2], report, sizeof report, &v), 0);
    assert_int_equal(v, -500);
    assert_int_equal(hid_field_get(&m.axis[0], report, sizeof report, &v), 0);
    assert_int_equal(v, 500);
    assert_int_equal(hid_field_get(&m.axis[1], report, sizeof report, &v), 0);
    assert_int_equal(v, -32768);
    /* One byte short: refused, not read past. */
    assert_int_equal(hid_field_get(&m.axis[1], report, sizeof report - 1, &v), -1);
}

static void refused(const unsigned char *d, size_t n, const char *needle);

static void put32(unsigned char *p, uint32_t v)
{
    p[0] = (unsigned char)v;
    p[1] = (unsigned char)(v >> 8);
    p[2] = (unsigned char)(v >> 16);
    p[3] = (unsigned char)(v >> 24);
}

/* X Y Z 16-bit after Compass 3D, with the globals given: logical range,
 * physical range (0, 0: none), unit (0: no Unit item), exponent nibble. */
static size_t flux_descriptor(unsigned char *d, long lmin, long lmax, long pmin, long pmax,
                              uint32_t unit, unsigned exponent)
{
    static const unsigned char head[] = {0x05, 0x20, 0x09, 0x83, 0xA1, 0x00, 0x0A, 0x85,
                                         0x04, 0x0A, 0x86, 0x04, 0x0A, 0x87, 0x04};
    const long values[4] = {lmin, lmax, pmin, pmax};
    static const unsigned char tags[4] = {0x17, 0x27, 0x37, 0x47}; /* 4-byte globals */
    size_t n = sizeof head, i;
    memcpy(d, head, sizeof head);
    for (i = 0; i < 4; i++) {
        d[n++] = tags[i];
        put32(d + n, (uint32_t)values[i]);
        n += 4;
    }
    if (unit != 0) {
        d[n++] = 0x67;
        put32(d + n, unit);
        n += 4;
    }
    d[n++] = 0x55;
    d[n++] = (unsigned char)exponent;
    d[n++] = 0x75;
    d[n++] = 0x10;
    d[n++] = 0x95;
    d[n++] = 0x03;
    d[n++] = 0x81;
    d[n++] = 0x02;
    d[n++] = 0xC0;
    return n;
}

/* HID 1.11 6.2.2.7: counts map from the logical onto the physical range, in
 * the unit times 10^exponent; without a physical range they are physical;
 * without a Unit item the flux is in Gauss (HUTRR39). */
static void test_hid_physical_range_and_default_unit(void **state)
{
    static const struct {
        long lmin, lmax, pmin, pmax;
        uint32_t unit;
        double per_count, offset;
        int assumed;
    } cases[] = {
        /* 1e-5 G counts as they are */
        {-32768, 32767, 0, 0, 0x00F0E101u, 1.0, 0.0, 0},
        /* a physical range 100 times the logical one: 100 nT a count */
        {-32768, 32767, -3276800, 3276700, 0x00F0E101u, 100.0, 0.0, 0},
        /* unsigned counts onto a signed range: 2 nT a count, offset */
        {0, 65535, -65536, 65534, 0, 2.0, -65536.0, 1},
        /* no Unit item, no physical range */
        {-32768, 32767, 0, 0, 0, 1.0, 0.0, 1},
    };
    unsigned char d[64];
    size_t i;
    (void)state;
    for (i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        hid_magnetometer m;
        const char *why = NULL;
        size_t n = flux_descriptor(d, cases[i].lmin, cases[i].lmax, cases[i].pmin, cases[i].pmax,
                                   cases[i].unit, 0x0B /* -5 */);
        int k;
        assert_int_equal(hid_parse_magnetometer(d, n, &m, &why), 0);
        for (k = 0; k < 3; k++) {
            assert_true(m.axis[k].nT_per_count == cases[i].per_count);
            assert_true(m.axis[k].nT_offset == cases[i].offset);
            assert_int_equal(m.axis[k].unit_assumed, cases[i].assumed);
            assert_int_equal(m.axis[k].is_signed, cases[i].lmin < 0);
        }
    }
    {
        hid_magnetometer m;
        const char *why = NULL;
        /* a unit that is not Gauss (SI linear length): no conversion, so the
         * back-end asks for unit_nT */
        size_t n = flux_descriptor(d, -100, 100, 0, 0, 0x00000011u, 0);
        assert_int_equal(hid_parse_magnetometer(d, n, &m, &why), 0);
        assert_true(m.axis[0].nT_per_count == 0.0);
        /* a physical range over a logical range of one value */
        refused(d, flux_descriptor(d, 5, 5, 0, 100, 0, 0), "empty logical range");
    }
}

static void test_hid_fields_at_odd_bits(void **state)
{
    hid_field f;
    unsigned char data[4];
    int64_t v;
    int offset;
    (void)state;
    memset(&f, 0, sizeof f);
    f.present = 1;
    f.bit_size = 12;
    for (offset = 0; offset <= 20; offset++) {
        f.bit_offset = (unsigned)offset;
        f.is_signed = 1;
        memset(data, 0xA5, sizeof data);
        assert_int_equal(hid_field_set(&f, data, sizeof data, -1234), 0);
        assert_int_equal(hid_field_get(&f, data, sizeof data, &v), 0);
        assert_int_equal(v, -1234);
        f.is_signed = 0;
        assert_int_equal(hid_field_get(&f, data, sizeof data, &v), 0);
        assert_int_equal(v, 4096 - 1234);
    }
    f.bit_offset = 21;
    assert_int_equal(hid_field_get(&f, data, sizeof data, &v), -1);
}

static void refused(const unsigned char *d, size_t n, const char *needle)
{
    hid_magnetometer m;
    const char *why = NULL;
    assert_int_equal(hid_parse_magnetometer(d, n, &m, &why), -1);
    assert_non_null(why);
    if (strstr(why, needle) == NULL)
        fail_msg("'%s' does not say '%s'", why, needle);
}

static void test_hid_malformed(void **state)
{
    static const unsigned char truncated[] = {0x05, 0x20, 0x0A, 0x85};
    static const unsigned char pop[] = {0xB4};
    static const unsigned char open_collection[] = {0x05, 0x20, 0x09, 0x83, 0xA1, 0x00};
    static const unsigned char close_only[] = {0xC0};
    static const unsigned char big_size[] = {0x05, 0x20, 0x09, 0x83, 0xA1, 0x00, 0x75,
                                             0x21, 0x95, 0x01, 0x81, 0x02, 0xC0};
    static const unsigned char long_item[] = {0xFE, 0x10, 0x00, 0x01};
    static const unsigned char no_magnetometer[] = {0x05, 0x01, 0x09, 0x02, 0xA1, 0x01, 0xC0};
    static const unsigned char report_id_zero[] = {0x85, 0x00};
    unsigned char deep[40];
    size_t i;
    (void)state;
    refused(truncated, sizeof truncated, "runs past the end");
    refused(pop, sizeof pop, "pop without push");
    refused(open_collection, sizeof open_collection, "not closed");
    refused(close_only, sizeof close_only, "without collection");
    refused(big_size, sizeof big_size, "above 32 bits");
    refused(long_item, sizeof long_item, "long item");
    refused(no_magnetometer, sizeof no_magnetometer, "no Compass 3D");
    refused(report_id_zero, sizeof report_id_zero, "report ID 0");
    for (i = 0; i < sizeof deep; i += 2) {
        deep[i] = 0xA1;
        deep[i + 1] = 0x00;
    }
    refused(deep, sizeof deep, "nested too deep");
    /* Every prefix of a good descriptor is refused cleanly. */
    for (i = 0; i < sizeof layout_a; i++) {
        hid_magnetometer m;
        const char *why;
        assert_int_equal(hid_parse_magnetometer(layout_a, i, &m, &why), -1);
    }
}

/* --- USB frames ------------------------------------------------------------ */

static void frame(unsigned char *f, uint32_t sequence, int k)
{
    float scale = 0.25f;
    uint32_t bits;
    memset(f, 0, USB_FRAME_SIZE);
    f[0] = 'F';
    f[1] = 'X';
    f[2] = 1;
    f[3] = 1;
    put32(f + 4, sequence);
    put32(f + 8, (uint32_t)(1000 * k));
    put32(f + 16, (uint32_t)(int32_t)(k - 100));
    put32(f + 20, (uint32_t)(int32_t)(-3 * k));
    put32(f + 24, (uint32_t)(int32_t)(7 * k));
    memcpy(&bits, &scale, sizeof bits);
    put32(f + 28, bits);
    put32(f + 32, 50000000u + (uint32_t)k);
    put32(f + 36, (uint32_t)crc32(0L, f, 36));
}

static void test_usb_frames_split_anywhere(void **state)
{
    enum { N = 6 };
    unsigned char stream[N * USB_FRAME_SIZE];
    size_t cut;
    int k;
    (void)state;
    for (k = 0; k < N; k++)
        frame(stream + k * USB_FRAME_SIZE, (uint32_t)k, k);
    for (cut = 0; cut <= sizeof stream; cut++) {
        usb_frame_decoder d;
        fluxcal_reading r[N];
        size_t used, n;
        usb_frame_decoder_init(&d);
        n = usb_frame_decode(&d, stream, cut, r, N, &used);
        assert_int_equal(used, cut);
        n += usb_frame_decode(&d, stream + cut, sizeof stream - cut, r + n, N - n, &used);
        assert_int_equal(n, N);
        for (k = 0; k < N; k++) {
            assert_true(r[k].b_nT[0] == 0.25 * (k - 100));
            assert_true(r[k].b_nT[1] == 0.25 * (-3 * k));
            assert_true(r[k].b_nT[2] == 0.25 * (7 * k));
            assert_true(r[k].t_s == k / 1000.0);
            assert_true(r[k].ref_nT == (50000000 + k) / 1e3);
        }
        assert_int_equal(d.lost + d.gaps + d.corrupt, 0);
    }
}

static void test_usb_gaps_wrap_and_corruption(void **state)
{
    unsigned char s[8 * USB_FRAME_SIZE];
    usb_frame_decoder d;
    fluxcal_reading r[8];
    size_t used;
    (void)state;
    frame(s, 0xFFFFFFFEu, 0);
    frame(s + 40, 0xFFFFFFFFu, 1);
    frame(s + 80, 0, 2);  /* wraps: no gap */
    frame(s + 120, 4, 3); /* 1, 2, 3 lost */
    frame(s + 160, 5, 4);
    s[160 + 17] ^= 0x40;  /* corrupt: CRC fails */
    frame(s + 200, 6, 5); /* follows a corrupt frame: not lost */
    frame(s + 240, 2, 6); /* far behind: a restart, a gap with nothing lost */
    frame(s + 280, 3, 7);
    s[280 + 2] = 2; /* an unknown protocol version: corrupt */
    usb_frame_decoder_init(&d);
    assert_int_equal(usb_frame_decode(&d, s, sizeof s, r, 8, &used), 6);
    assert_int_equal(used, sizeof s);
    assert_int_equal(d.lost, 3);
    assert_int_equal(d.gaps, 2);
    assert_int_equal(d.corrupt, 2);
    /* Output room runs out: the rest is fed again. */
    usb_frame_decoder_init(&d);
    assert_int_equal(usb_frame_decode(&d, s, sizeof s, r, 2, &used), 2);
    assert_int_equal(used, 80);
}

/* The over-range flag (bit 1) of each frame reaches the decoder's flags
 * in the order of the readings, a frame split across two calls included. */
static void test_usb_over_range_flag(void **state)
{
    unsigned char s[40 * 4], flags[4];
    fluxcal_reading r[4];
    usb_frame_decoder d;
    size_t used, n;
    int k;
    (void)state;
    for (k = 0; k < 4; k++) {
        frame(s + 40 * k, (uint32_t)k, k);
        if (k == 1 || k == 2) {
            s[40 * k + 3] |= 0x02;
            put32(s + 40 * k + 36, (uint32_t)crc32(0L, s + 40 * k, 36));
        }
    }
    usb_frame_decoder_init(&d);
    memset(flags, 9, sizeof flags);
    d.over_range = flags;
    n = usb_frame_decode(&d, s, 100, r, 4, &used);
    d.over_range = flags + n;
    n += usb_frame_decode(&d, s + used, sizeof s - used, r + n, 4 - n, &used);
    assert_int_equal(n, 4);
    assert_int_equal(flags[0], 0);
    assert_int_equal(flags[1], 1);
    assert_int_equal(flags[2], 1);
    assert_int_equal(flags[3], 0);
}

static void test_usb_garbage_between_frames(void **state)
{
    unsigned char s[3 * USB_FRAME_SIZE + 7];
    usb_frame_decoder d;
    fluxcal_reading r[3];
    size_t used;
    (void)state;
    frame(s, 0, 0);
    memcpy(s + 40, "FX\x01junk", 7);
    frame(s + 47, 1, 1);
    frame(s + 87, 2, 2);
    usb_frame_decoder_init(&d);
    assert_int_equal(usb_frame_decode(&d, s, sizeof s, r, 3, &used), 3);
    assert_int_equal(d.corrupt, 1);
    assert_int_equal(d.lost, 0);
}

/* One frame per transfer, as the protocol sends them: a corrupt frame whose
 * last bytes look like the start of a sync word must cost itself only. The
 * search starts again at the byte after the failed candidate, also when the
 * candidate was carried over from the transfer before. */
static void test_usb_resync_after_a_corrupt_frame(void **state)
{
    static const unsigned char tails[][2] = {{0x00, 0x46}, {0x46, 0x58}, {0x46, 0x46}};
    size_t t;
    (void)state;
    for (t = 0; t < sizeof tails / sizeof tails[0]; t++) {
        unsigned char f[5][USB_FRAME_SIZE];
        usb_frame_decoder d;
        fluxcal_reading r[5];
        size_t n = 0, used, k;
        for (k = 0; k < 5; k++)
            frame(f[k], (uint32_t)k, (int)k);
        f[1][16] ^= 0x01; /* a payload bit: the CRC fails */
        f[1][38] = tails[t][0];
        f[1][39] = tails[t][1];
        usb_frame_decoder_init(&d);
        for (k = 0; k < 5; k++) {
            n += usb_frame_decode(&d, f[k], USB_FRAME_SIZE, r + n, 5 - n, &used);
            assert_int_equal(used, USB_FRAME_SIZE);
        }
        assert_int_equal(n, 4);
        assert_true(r[1].b_nT[0] == 0.25 * (2 - 100)); /* the frame after the bad one */
        assert_int_equal(d.corrupt, 1);
        assert_int_equal(d.lost, 0);
    }
}

/* Any one damaged byte of a frame, with the stream cut into transfers of
 * any one size: every other frame arrives, and the damage is one corrupt
 * frame (or, in the sync word itself, one frame never seen: lost). */
static void test_usb_one_damaged_byte_costs_one_frame(void **state)
{
    enum { N = 5 };
    unsigned char stream[N * USB_FRAME_SIZE];
    size_t at, cut, k;
    (void)state;
    for (at = USB_FRAME_SIZE; at < 2 * USB_FRAME_SIZE; at++)
        for (cut = 1; cut <= 2 * USB_FRAME_SIZE; cut += 7) {
            usb_frame_decoder d;
            fluxcal_reading r[N];
            size_t n = 0, off = 0, used;
            for (k = 0; k < N; k++)
                frame(stream + k * USB_FRAME_SIZE, (uint32_t)k, (int)k);
            stream[at] ^= 0x10;
            usb_frame_decoder_init(&d);
            while (off < sizeof stream) {
                size_t piece = sizeof stream - off < cut ? sizeof stream - off : cut;
                n += usb_frame_decode(&d, stream + off, piece, r + n, N - n, &used);
                assert_int_equal(used, piece);
                off += piece;
            }
            assert_int_equal(n, N - 1);
            assert_int_equal(d.corrupt, at < USB_FRAME_SIZE + 2 ? 0 : 1);
            assert_int_equal(d.lost, at < USB_FRAME_SIZE + 2 ? 1 : 0);
        }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_hid_layout_a),
        cmocka_unit_test(test_hid_layout_b),
        cmocka_unit_test(test_hid_physical_range_and_default_unit),
        cmocka_unit_test(test_hid_fields_at_odd_bits),
        cmocka_unit_test(test_hid_malformed),
        cmocka_unit_test(test_usb_frames_split_anywhere),
        cmocka_unit_test(test_usb_over_range_flag),
        cmocka_unit_test(test_usb_resync_after_a_corrupt_frame),
        cmocka_unit_test(test_usb_one_damaged_byte_costs_one_frame),
        cmocka_unit_test(test_usb_gaps_wrap_and_corruption),
        cmocka_unit_test(test_usb_garbage_between_frames),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
