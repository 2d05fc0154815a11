/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "hid_descriptor.h"

#include <string.h>

#define STACK_DEPTH 8
#define COLLECTION_DEPTH 16
#define LOCAL_USAGES 64

/* The HID Sensor Usages' Gauss: mass^1 time^-2 current^-1 in SI linear
 * (HidSensorSpec.h, 0x01 0xE1 0xF0 0x00). */
#define HID_UNIT_GAUSS 0x00F0E101u

typedef struct globals {
    unsigned page;
    long logical_min, logical_max, physical_min, physical_max;
    long unit_exponent;
    unsigned long unit;
    unsigned report_size, report_id, report_count;
} globals;

static long signed_value(const unsigned char *p, unsigned size)
{
    switch (size) {
    case 1:
        return (long)(int8_t)p[0];
    case 2:
        return (long)(int16_t)(uint16_t)(p[0] | p[1] << 8);
    case 4:
        return (long)(int32_t)((uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 |
                               (uint32_t)p[3] << 24);
    default:
        return 0;
    }
}

static unsigned long unsigned_value(const unsigned char *p, unsigned size)
{
    unsigned long v = 0;
    unsigned i;
    for (i = 0; i < size; i++)
        v |= (unsigned long)p[i] << (8 * i);
    return v;
}

/* The unit exponent is a 4-bit two's complement nibble (HID 1.11 6.2.2.7);
 * some devices write a whole signed byte instead. */
static long exponent_of(const unsigned char *p, unsigned size)
{
    unsigned long v = unsigned_value(p, size);
    if (size == 1 && v <= 0x0F)
        return v >= 8 ? (long)v - 16 : (long)v;
    return signed_value(p, size);
}

/* 10^k, exact for |k| <= 22 (and correctly rounded for negative k), so
 * that a count in 1e-5 G is 1 nT exactly and not 1.0000000000000002. */
static double power_of_ten(long k)
{
    double p = 1.0;
    long i;
    for (i = 0; i < (k < 0 ? -k : k); i++)
        p *= 10.0;
    return k < 0 ? 1.0 / p : p;
}

/* How a flux field's counts become nT. The physical range defaults to the
 * logical one when both its ends are 0 (HID 1.11 6.2.2.7); a field without a
 * unit has its usage's default unit, Gauss for Magnetic Flux (HUTRR39).
 * Returns -1 for a physical range over an empty logical one. */
static int flux_scale(const globals *g, hid_field *f)
{
    double gauss_nT, ratio;
    f->logical_min = g->logical_min;
    f->logical_max = g->logical_max;
    f->physical_given = g->physical_min != 0 || g->physical_max != 0;
    f->physical_min = f->physical_given ? g->physical_min : g->logical_min;
    f->physical_max = f->physical_given ? g->physical_max : g->logical_max;
    f->unit_assumed = g->unit == 0;
    if ((g->unit != HID_UNIT_GAUSS && g->unit != 0) || g->unit_exponent < -20 ||
        g->unit_exponent > 20)
        return 0; /* a unit this reader does not know: nT_per_count stays 0 */
    gauss_nT = power_of_ten(5 + g->unit_exponent); /* 1 G = 10^5 nT */
    if (!f->physical_given) {
        f->nT_per_count = gauss_nT;
        return 0;
    }
    if (g->logical_max <= g->logical_min)
        return -1;
    ratio = ((double)f->physical_max - (double)f->physical_min) /
            ((double)g->logical_max - (double)g->logical_min);
    f->nT_per_count = ratio * gauss_nT;
    f->nT_offset = ((double)f->physical_min - ratio * (double)g->logical_min) * gauss_nT;
    return 0;
}

int hid_parse_magnetometer(const unsigned char *d, size_t length, hid_magnetometer *m,
                           const char **why)
{
    globals g, stack[STACK_DEPTH];
    unsigned long usages[LOCAL_USAGES];
    unsigned collection_usage[COLLECTION_DEPTH];
    size_t n_usages = 0, depth = 0, sp = 0, i = 0;
    unsigned long usage_min = 0;
    int have_usage_min = 0, compass_depth = -1, found_compass = 0;
    unsigned input_bits[256], feature_bits[256];
    memset(m, 0, sizeof *m);
    memset(&g, 0, sizeof g);
    memset(input_bits, 0, sizeof input_bits);
    memset(feature_bits, 0, sizeof feature_bits);
    *why = "no Compass 3D collection with Magnetic Flux X, Y and Z input fields";
    while (i < length) {
        unsigned char prefix = d[i];
        unsigned size, type, tag;
        const unsigned char *data;
        unsigned long uvalue;
        if (prefix == 0xFE) { /* long item: skip it */
            if (i + 2 >= length || i + 3 + d[i + 1] > length) {
                *why = "malformed report descriptor (a long item runs past the end)";
                return -1;
            }
            i += 3 + d[i + 1];
            continue;
        }
        size = prefix & 3u;
        if (size == 3)
            size = 4;
        type = (prefix >> 2) & 3u;
        tag = prefix >> 4;
        if (i + 1 + size > length) {
            *why = "malformed report descriptor (an item runs past the end)";
            return -1;
        }
        data = d + i + 1;
        uvalue = unsigned_value(data, size);
        i += 1 + size;
        if (type == 1) { /* global */
            switch (tag) {
            case 0x0:
                g.page = (unsigned)uvalue;
                break;
            case 0x1:
                g.logical_min = signed_value(data, size);
                break;
            case 0x2:
                g.logical_max = signed_value(data, size);
                break;
            case 0x3:
                g.physical_min = signed_value(data, size);
                break;
            case 0x4:
                g.physical_max = signed_value(data, size);
                break;
            case 0x5:
                g.unit_exponent = exponent_of(data, size);
                break;
            case 0x6:
                g.unit = uvalue;
                break;
            case 0x7:
                g.report_size = (unsigned)uvalue;
                break;
            case 0x8:
                if (uvalue == 0 || uvalue > 255) {
                    *why = "malformed report descriptor (report ID 0 or above 255)";
                    return -1;
                }
                g.report_id = (unsigned)uvalue;
                m->uses_report_ids = 1;
                break;
            case 0x9:
                g.report_count = (unsigned)uvalue;
                break;
            case 0xA:
                if (sp == STACK_DEPTH) {
                    *why = "malformed report descriptor (push nested too deep)";
                    return -1;
                }
                stack[sp++] = g;
                break;
            case 0xB:
                if (sp == 0) {
                    *why = "malformed report descriptor (pop without push)";
                    return -1;
                }
                g = stack[--sp];
                break;
            default:
                break;
            }
            continue;
        }
        if (type == 2) { /* local */
            unsigned long usage = size == 4 ? uvalue : ((unsigned long)g.page << 16) | uvalue;
            if (tag == 0x0 && n_usages < LOCAL_USAGES)
                usages[n_usages++] = usage;
            else if (tag == 0x1) {
                usage_min = usage;
                have_usage_min = 1;
            } else if (tag == 0x2 && have_usage_min) {
                unsigned long u;
                for (u = usage_min; u <= usage && n_usages < LOCAL_USAGES; u++)
                    usages[n_usages++] = u;
            }
            continue;
        }
        if (type != 0) {
            *why = "malformed report descriptor (reserved item type)";
            return -1;
        }
        /* main */
        if (tag == 0xA) { /* collection */
            if (depth == COLLECTION_DEPTH) {
                *why = "malformed report descriptor (collections nested too deep)";
                return -1;
            }
            collection_usage[depth] = n_usages > 0 ? (unsigned)usages[0] : 0;
            if (collection_usage[depth] == (HID_PAGE_SENSOR << 16 | HID_USAGE_COMPASS_3D) &&
                compass_depth < 0 && !found_compass)
                compass_depth = (int)depth;
            depth++;
        } else if (tag == 0xC) { /* end collection */
            if (depth == 0) {
                *why = "malformed report descriptor (end collection without collection)";
                return -1;
            }
            depth--;
            if ((int)depth == compass_depth) {
                compass_depth = -1;
                found_compass = 1;
            }
        } else if (tag == 0x8 || tag == 0xB || tag == 0x9) { /* input, feature, output */
            unsigned *bits = tag == 0x8   ? &input_bits[g.report_id]
                             : tag == 0xB ? &feature_bits[g.report_id]
                                          : NULL;
            unsigned k, total;
            int variable = (uvalue & 0x02u) != 0, constant = (uvalue & 0x01u) != 0;
            if (g.report_size == 0 || g.report_size > 32 || g.report_count > 1024) {
                *why = "malformed report descriptor (report size 0, above 32 bits, or count "
                       "above 1024)";
                return -1;
            }
            total = g.report_size * g.report_count;
            if (bits != NULL && *bits + total > 8u * HID_REPORT_MAX) {
                *why = "malformed report descriptor (a report longer than 4096 bytes)";
                return -1;
            }
            for (k = 0; bits != NULL && compass_depth >= 0 && !constant && k < g.report_count;
                 k++) {
                hid_field f;
                unsigned long usage = n_usages == 0 ? 0
                                      : variable    ? usages[k < n_usages ? k : n_usages - 1]
                                                    : collection_usage[depth - 1];
                hid_field *slot = NULL;
                memset(&f, 0, sizeof f);
                f.present = 1;
                f.report_id = g.report_id;
                f.bit_offset = *bits + k * g.report_size;
                f.bit_size = g.report_size;
                f.is_signed = g.logical_min < 0;
                if ((usage >> 16) != HID_PAGE_SENSOR)
                    continue;
                usage &= 0xFFFFu;
                if (tag == 0x8 && variable && usage >= HID_USAGE_FLUX_X &&
                    usage <= HID_USAGE_FLUX_Z) {
                    slot = &m->axis[usage - HID_USAGE_FLUX_X];
                    if (flux_scale(&g, &f) < 0) {
                        *why = "malformed report descriptor (a physical range over an empty "
                               "logical range)";
                        return -1;
                    }
                } else if (tag == 0xB && !variable &&
                           (usage == HID_USAGE_REPORTING_STATE || usage == HID_USAGE_POWER_STATE)) {
                    unsigned long want = usage == HID_USAGE_REPORTING_STATE
                                             ? HID_SELECTOR_REPORT_ALL_EVENTS
                                             : HID_SELECTOR_POWER_D0;
                    size_t s;
                    slot =
                        usage == HID_USAGE_REPORTING_STATE ? &m->reporting_state : &m->power_state;
                    f.value = -1;
                    for (s = 0; s < n_usages; s++)
                        if ((usages[s] & 0xFFFFu) == want)
                            f.value = g.logical_min + (long)s;
                    if (f.value < 0)
                        continue;
                } else if (tag == 0xB && variable && usage == HID_USAGE_REPORT_INTERVAL) {
                    slot = &m->report_interval;
                }
                if (slot != NULL && !slot->present)
                    *slot = f;
            }
            if (bits != NULL)
                *bits += total;
        }
        n_usages = 0;
        have_usage_min = 0;
    }
    if (depth != 0) {
        *why = "malformed report descriptor (a collection is not closed)";
        return -1;
    }
    for (i = 0; i < 3; i++)
        if (!m->axis[i].present)
            return -1;
    if (m->axis[1].report_id != m->axis[0].report_id ||
        m->axis[2].report_id != m->axis[0].report_id) {
        *why = "Magnetic Flux X, Y and Z are in different reports";
        return -1;
    }
    m->input_bytes = (input_bits[m->axis[0].report_id] + 7) / 8;
    for (i = 0; i < 256; i++)
        m->feature_bytes[i] = (feature_bits[i] + 7) / 8;
    return 0;
}

/* The field is a real one and lies within len bytes. */
static int field_fits(const hid_field *f, size_t len)
{
    return f->present && f->bit_size > 0 && f->bit_size <= 32 &&
           (size_t)f->bit_offset + f->bit_size <= 8 * len;
}

int hid_field_get(const hid_field *f, const unsigned char *data, size_t len, int64_t *value)
{
    uint64_t raw = 0;
    unsigned b;
    if (!field_fits(f, len))
        return -1;
    for (b = 0; b < f->bit_size; b++) {
        unsigned bit = f->bit_offset + b;
        if (data[bit / 8] & (1u << (bit % 8)))
            raw |= (uint64_t)1 << b;
    }
    if (f->is_signed && (raw & ((uint64_t)1 << (f->bit_size - 1))))
        *value = (int64_t)raw - ((int64_t)1 << f->bit_size);
    else
        *value = (int64_t)raw;
    return 0;
}

int hid_field_set(const hid_field *f, unsigned char *data, size_t len, int64_t value)
{
    unsigned b;
    if (!field_fits(f, len))
        return -1;
    for (b = 0; b < f->bit_size; b++) {
        unsigned bit = f->bit_offset + b;
        if (((uint64_t)value >> b) & 1u)
            data[bit / 8] |= (unsigned char)(1u << (bit % 8));
        else
            data[bit / 8] &= (unsigned char)~(1u << (bit % 8));
    }
    return 0;
}
