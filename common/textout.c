/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "textout.h"

#include <stdio.h>
#include <string.h>

#include "numtext.h"

void text_out_init(text_out *out, char *buffer, size_t size)
{
    out->buffer = buffer;
    out->size = buffer != NULL ? size : 0;
    out->length = 0;
}

void text_out_bytes(text_out *out, const char *bytes, size_t n)
{
    /* one byte of the buffer stays for the NUL */
    if (out->length < out->size) {
        size_t room = out->size - 1 - out->length;
        memcpy(out->buffer + out->length, bytes, n < room ? n : room);
    }
    out->length += n;
}

void text_out_str(text_out *out, const char *text)
{
    text_out_bytes(out, text, strlen(text));
}

/* A number snprintf wrote in the process's locale, in the C locale's: the
 * radix (whatever bytes stand between the digits that are not digits,
 * signs, exponent letters or padding) becomes a point. */
static void put_c_locale_number(text_out *out, const char *text)
{
    char c_form[512];
    size_t n = 0;
    const unsigned char *p;
    for (p = (const unsigned char *)text; *p != '\0' && n + 1 < sizeof c_form; p++) {
        int plain = (*p >= '0' && *p <= '9') || (*p >= 'a' && *p <= 'z') ||
                    (*p >= 'A' && *p <= 'Z') || *p == '+' || *p == '-' || *p == ' ';
        if (plain)
            c_form[n++] = (char)*p;
        else if (n == 0 || c_form[n - 1] != '.')
            c_form[n++] = '.';
    }
    text_out_bytes(out, c_form, n);
}

/* The conversion spec starting at f (after its '%') into spec, and its
 * length in *used; 0 for one this formatter does not know. */
static char spec_of(const char *f, char spec[32], size_t *used)
{
    size_t n = 0;
    spec[n++] = '%';
    while (*f != '\0' && strchr("-+ #0123456789.zl", *f) != NULL && n < 30)
        spec[n++] = *f++;
    if (*f == '\0' || strchr("diuxXcsefgEG%", *f) == NULL || n >= 30)
        return 0;
    spec[n++] = *f;
    spec[n] = '\0';
    *used = n - 1;
    return *f;
}

void text_out_vformat(text_out *out, const char *format, va_list args)
{
    const char *f = format;
    while (*f != '\0') {
        const char *percent = strchr(f, '%');
        char spec[32], piece[512];
        size_t used = 0;
        char conversion;
        if (percent == NULL) {
            text_out_str(out, f);
            return;
        }
        text_out_bytes(out, f, (size_t)(percent - f));
        conversion = spec_of(percent + 1, spec, &used);
        f = percent + 1 + used;
        if (conversion == 0) { /* not ours: written as it stands */
            text_out_bytes(out, "%", 1);
            continue;
        }
        switch (conversion) {
        case '%':
            text_out_bytes(out, "%", 1);
            break;
        case 's':
            text_out_str(out, va_arg(args, const char *));
            break;
        case 'e':
        case 'f':
        case 'g':
        case 'E':
        case 'G':
            snprintf(piece, sizeof piece, spec, va_arg(args, double));
            put_c_locale_number(out, piece);
            break;
        default:
            if (strstr(spec, "zu") != NULL || strstr(spec, "zd") != NULL)
                snprintf(piece, sizeof piece, spec, va_arg(args, size_t));
            else if (strstr(spec, "ll") != NULL)
                snprintf(piece, sizeof piece, spec, va_arg(args, long long));
            else if (strchr(spec, 'l') != NULL)
                snprintf(piece, sizeof piece, spec, va_arg(args, long));
            else
                snprintf(piece, sizeof piece, spec, va_arg(args, int));
            text_out_str(out, piece);
            break;
        }
    }
}

void text_out_format(text_out *out, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    text_out_vformat(out, format, args);
    va_end(args);
}

void text_out_number(text_out *out, double v)
{
    char text[NUM_TEXT_MAX];
    text_out_bytes(out, text, num_format(v, text));
}

void text_out_comment(text_out *out, const char *text)
{
    const unsigned char *p;
    for (p = (const unsigned char *)text; *p != '\0'; p++) {
        if (*p == '\\')
            text_out_str(out, "\\\\");
        else if (*p == '\n')
            text_out_str(out, "\\n");
        else if (*p == '\t')
            text_out_str(out, "\\t");
        else if (*p == '\r')
            text_out_str(out, "\\r");
        else if (*p < 0x20 || *p == 0x7f)
            text_out_format(out, "\\x%02x", *p);
        else
            text_out_bytes(out, (const char *)p, 1);
    }
}

void text_out_c_comment(text_out *out, const char *text)
{
    const unsigned char *p;
    for (p = (const unsigned char *)text; *p != '\0'; p++) {
        if (*p < 0x20 || *p == 0x7f)
            text_out_format(out, "\\x%02X", *p);
        else if (*p == '*' && p[1] == '/')
            text_out_str(out, "*\\");
        else
            text_out_bytes(out, (const char *)p, 1);
    }
}

/* Where text cut at end should end so that no UTF-8 sequence is left
 * half: before a lead byte whose sequence the cut runs into. */
static size_t whole_characters(const char *text, size_t end)
{
    size_t lead = end, length;
    unsigned char c;
    while (lead > 0 && ((unsigned char)text[lead - 1] & 0xC0) == 0x80)
        lead--;
    if (lead == 0)
        return end;
    c = (unsigned char)text[lead - 1];
    length = c >= 0xF0 ? 4 : c >= 0xE0 ? 3 : c >= 0xC0 ? 2 : 1;
    return lead - 1 + length > end ? lead - 1 : end;
}

int text_out_finish(text_out *out, size_t *needed)
{
    if (needed != NULL)
        *needed = out->length + 1;
    if (out->size == 0)
        return -1;
    if (out->length < out->size) {
        out->buffer[out->length] = '\0';
        return 0;
    }
    out->buffer[whole_characters(out->buffer, out->size - 1)] = '\0';
    return -1;
}

int text_is_identifier(const char *name, size_t max)
{
    size_t i, length = strlen(name);
    if (length == 0 || length > max || (name[0] >= '0' && name[0] <= '9'))
        return 0;
    for (i = 0; i < length; i++) {
        char c = name[i];
        if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
              c == '_'))
            return 0;
    }
    return 1;
}
