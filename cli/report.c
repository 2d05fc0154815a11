/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "report.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "angles.h"

#define WIDTH 1000
#define PLOT_LEFT 90
#define PLOT_WIDTH 870
#define MAX_POINTS 1500 /* above this a series is drawn as a min/max envelope */
#define MAX_MAP_POINTS 3000

static const char *const colour_before = "#1f77b4";
static const char *const colour_after = "#2ca02c";
static const char *const colour_reference = "#000000";
static const char *const colour_histogram = "#ff7f0e";
static const char *const colour_normal = "#d62728";
static const char *const colour_covered = "#c7e9c0";
static const char *const colour_empty = "#fee0d2";
static const char *const colour_outlier = "#d62728";

typedef struct axes {
    double left, top, width, height;
    double x_min, x_max, y_min, y_max;
} axes;

static double to_x(const axes *a, double x)
{
    return a->left + (x - a->x_min) / (a->x_max - a->x_min) * a->width;
}

static double to_y(const axes *a, double y)
{
    return a->top + a->height - (y - a->y_min) / (a->y_max - a->y_min) * a->height;
}

static void text_escaped(FILE *out, const char *s)
{
    for (; *s != '\0'; s++) {
        if (*s == '<')
            fputs("&lt;", out);
        else if (*s == '>')
            fputs("&gt;", out);
        else if (*s == '&')
            fputs("&amp;", out);
        else if ((unsigned char)*s >= 0x20)
            fputc(*s, out);
    }
}

/* A step of 1, 2 or 5 times a power of ten giving about 'target' ticks. */
static double nice_step(double span, int target)
{
    double raw = span / target, power = pow(10.0, floor(log10(raw))), f = raw / power;
    return (f < 1.5 ? 1.0 : f < 3.5 ? 2.0 : f < 7.5 ? 5.0 : 10.0) * power;
}

static void tick_label(FILE *out, double v, double step)
{
    int decimals = step >= 1.0 ? 0 : (int)ceil(-log10(step) - 1e-9);
    if (fabs(v) < step * 1e-6)
        v = 0.0;
    fprintf(out, "%.*f", decimals, v);
}

static void draw_axes(FILE *out, const axes *a, const char *title, const char *x_label,
                      const char *y_label, int x_ticks)
{
    double step, v;
    fprintf(out,
            "<rect x=\"%.1f\" y=\"%.1f\" width=\"%.1f\" height=\"%.1f\" fill=\"#ffffff\" "
            "stroke=\"#444444\"/>\n",
            a->left, a->top, a->width, a->height);
    fprintf(out, "<text x=\"%.1f\" y=\"%.1f\" class=\"title\">", a->left, a->top - 12);
    text_escaped(out, title);
    fputs("</text>\n", out);
    step = nice_step(a->y_max - a->y_min, 6);
    for (v = ceil(a->y_min / step) * step; v <= a->y_max + step * 1e-9; v += step) {
        double y = to_y(a, v);
        fprintf(out, "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" class=\"grid\"/>",
                a->left, y, a->left + a->width, y);
        fprintf(out, "<text x=\"%.1f\" y=\"%.1f\" class=\"tick\" text-anchor=\"end\">", a->left - 6,
                y + 4);
        tick_label(out, v, step);
        fputs("</text>\n", out);
    }
    step = x_ticks > 0 ? (a->x_max - a->x_min) / x_ticks : nice_step(a->x_max - a->x_min, 10);
    for (v = ceil(a->x_min / step - 1e-9) * step; v <= a->x_max + step * 1e-9; v += step) {
        double x = to_x(a, v);
        fprintf(out, "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" class=\"grid\"/>", x,
                a->top, x, a->top + a->height);
        fprintf(out, "<text x=\"%.1f\" y=\"%.1f\" class=\"tick\" text-anchor=\"middle\">", x,
                a->top + a->height + 16);
        tick_label(out, v, step);
        fputs("</text>\n", out);
    }
    fprintf(out, "<text x=\"%.1f\" y=\"%.1f\" class=\"label\" text-anchor=\"middle\">",
            a->left + a->width / 2, a->top + a->height + 36);
    text_escaped(out, x_label);
    fprintf(out,
            "</text>\n<text class=\"label\" text-anchor=\"middle\" "
            "transform=\"translate(%.1f,%.1f) rotate(-90)\">",
            a->left - 62, a->top + a->height / 2);
    text_escaped(out, y_label);
    fputs("</text>\n", out);
}

typedef struct legend_entry {
    const char *colour;
    const char *label;
    int kind; /* 0 line, 1 dashed line, 2 box, 3 dot, 4 ring */
} legend_entry;

/* One row under the x-axis label, so it never covers data. */
static void draw_legend(FILE *out, const axes *a, const legend_entry *e, int n)
{
    double x = a->left, y = a->top + a->height + 56;
    int i;
    fputs("<g class=\"legend\">", out);
    for (i = 0; i < n; i++) {
        if (e[i].kind <= 1)
            fprintf(out,
                    "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"%s\" "
                    "stroke-width=\"2\"%s/>",
                    x, y, x + 28, y, e[i].colour,
                    e[i].kind == 1 ? " stroke-dasharray=\"6 4\"" : "");
        else if (e[i].kind == 2)
            fprintf(out,
                    "<rect x=\"%.1f\" y=\"%.1f\" width=\"28\" height=\"10\" fill=\"%s\" "
                    "stroke=\"#888888\"/>",
                    x, y - 5, e[i].colour);
        else if (e[i].kind == 3)
            fprintf(out, "<circle cx=\"%.1f\" cy=\"%.1f\" r=\"3\" fill=\"%s\"/>", x + 14, y,
                    e[i].colour);
        else
            fprintf(out,
                    "<circle cx=\"%.1f\" cy=\"%.1f\" r=\"4\" fill=\"none\" stroke=\"%s\" "
                    "stroke-width=\"1.5\"/>",
                    x + 14, y, e[i].colour);
        fprintf(out, "<text x=\"%.1f\" y=\"%.1f\" class=\"tick\">", x + 34, y + 4);
        text_escaped(out, e[i].label);
        fputs("</text>", out);
        /* DejaVu Sans at 11 px averages under 7 px a character. */
        x += 34 + 7.0 * (double)strlen(e[i].label) + 28;
    }
    fputs("</g>\n", out);
}

/* A series against the sample index: the points themselves when few, else
 * the min and max in each pixel column, so no sample's extreme is hidden. */
static void draw_series(FILE *out, const axes *a, const double *y, size_t n, const char *colour,
                        int dashed)
{
    size_t i;
    fprintf(out, "<path fill=\"none\" stroke=\"%s\" stroke-width=\"%s\"%s d=\"", colour,
            n <= MAX_POINTS ? "1.5" : "1", dashed ? " stroke-dasharray=\"6 4\"" : "");
    if (n <= MAX_POINTS) {
        for (i = 0; i < n; i++)
            fprintf(out, "%c%.2f %.2f", i == 0 ? 'M' : 'L', to_x(a, (double)i), to_y(a, y[i]));
    } else {
        int columns = (int)a->width, c;
        for (c = 0; c < columns; c++) {
            size_t first = (size_t)((double)n * c / columns);
            size_t last = (size_t)((double)n * (c + 1) / columns);
            double lo = HUGE_VAL, hi = -HUGE_VAL, x = a->left + c + 0.5;
            for (i = first; i < last && i < n; i++) {
                lo = y[i] < lo ? y[i] : lo;
                hi = y[i] > hi ? y[i] : hi;
            }
            if (lo > hi)
                continue;
            fprintf(out, "M%.1f %.2fL%.1f %.2f", x, to_y(a, lo), x,
                    hi > lo ? to_y(a, hi) : to_y(a, hi) - 0.5);
        }
    }
    fputs("\"/>\n", out);
    if (n <= 300 && !dashed)
        for (i = 0; i < n; i++)
            fprintf(out, "<circle cx=\"%.2f\" cy=\"%.2f\" r=\"2\" fill=\"%s\"/>",
                    to_x(a, (double)i), to_y(a, y[i]), colour);
    fputc('\n', out);
}

static int is_outlier(const report_input *in, size_t i)
{
    return in->outlier != NULL && in->outlier[i];
}

/* The range of a and b over the readings kept (all, when skip is NULL). */
static void range_of(const double *a, const double *b, size_t n, const unsigned char *skip,
                     double *lo, double *hi)
{
    size_t i;
    *lo = HUGE_VAL;
    *hi = -HUGE_VAL;
    for (i = 0; i < n; i++) {
        if (skip != NULL && skip[i])
            continue;
        *lo = a[i] < *lo ? a[i] : *lo;
        *hi = a[i] > *hi ? a[i] : *hi;
        *lo = b[i] < *lo ? b[i] : *lo;
        *hi = b[i] > *hi ? b[i] : *hi;
    }
    if (*lo > *hi)
        *lo = *hi = 0.0;
    if (!(*hi - *lo > 1e-9 * (fabs(*hi) + 1.0))) {
        double pad = 1e-6 * (fabs(*hi) + 1.0);
        *lo -= pad;
        *hi += pad;
    }
    {
        double pad = 0.06 * (*hi - *lo);
        *lo -= pad;
        *hi += pad;
    }
}

/* With outliers, the panel is scaled to the readings kept; the outliers
 * are drawn at its edge when beyond it, and ringed. */
static int modulus_panel(FILE *out, double top, const report_input *in, const double *modulus,
                         const char *colour, const char *title, const char *label,
                         int mark_outliers)
{
    axes a;
    legend_entry legend[3];
    double *shown = NULL;
    size_t i;
    int entries = 2;
    a.left = PLOT_LEFT;
    a.top = top;
    a.width = PLOT_WIDTH;
    a.height = 220;
    a.x_min = 0;
    a.x_max = in->n > 1 ? (double)(in->n - 1) : 1.0;
    range_of(modulus, in->reference_nT, in->n, mark_outliers ? in->outlier : NULL, &a.y_min,
             &a.y_max);
    if (mark_outliers && in->n_outliers > 0) {
        shown = calloc(in->n, sizeof *shown);
        if (shown == NULL)
            return -1;
        for (i = 0; i < in->n; i++)
            shown[i] = fmin(fmax(modulus[i], a.y_min), a.y_max);
        modulus = shown;
    }
    draw_axes(out, &a, title, "sample index", "|B| (nT)", 0);
    draw_series(out, &a, in->reference_nT, in->n, colour_reference, 1);
    draw_series(out, &a, modulus, in->n, colour, 0);
    if (shown != NULL) {
        /* one ring per pixel column at most, so the file stays small */
        double last_x = -1.0;
        for (i = 0; i < in->n; i++) {
            double x = to_x(&a, (double)i);
            if (!is_outlier(in, i) || (in->n_outliers > MAX_POINTS && x - last_x < 1.0))
                continue;
            fprintf(out,
                    "<circle cx=\"%.2f\" cy=\"%.2f\" r=\"4\" fill=\"none\" "
                    "stroke=\"%s\" stroke-width=\"1.5\"/>",
                    x, to_y(&a, modulus[i]), colour_outlier);
            last_x = x;
        }
        fputc('\n', out);
        legend[2].colour = colour_outlier;
        legend[2].label = in->n_outliers == 1 ? "the outlier set aside" : "outliers set aside";
        legend[2].kind = 4;
        entries = 3;
    }
    legend[0].colour = colour;
    legend[0].label = label;
    legend[0].kind = 0;
    legend[1].colour = colour_reference;
    legend[1].label = "reference |B|";
    legend[1].kind = 1;
    draw_legend(out, &a, legend, entries);
    free(shown);
    return 0;
}

static int histogram_panel(FILE *out, double top, const report_input *in)
{
    size_t n = 0, i, bins, *count;
    double lo = HUGE_VAL, hi = -HUGE_VAL, mean = 0.0, sd = 0.0, width, peak = 0.0;
    axes a;
    legend_entry legend[2];
    char label_bars[96], label_normal[96];
    for (i = 0; i < in->n; i++) {
        double r = in->modulus_after[i] - in->reference_nT[i];
        if (is_outlier(in, i))
            continue;
        lo = r < lo ? r : lo;
        hi = r > hi ? r : hi;
        mean += r;
        n++;
    }
    mean = n > 0 ? mean / (double)n : 0.0;
    for (i = 0; i < in->n; i++) {
        double r = in->modulus_after[i] - in->reference_nT[i] - mean;
        if (!is_outlier(in, i))
            sd += r * r / (double)n;
    }
    sd = sqrt(sd);
    if (!(hi > lo)) {
        lo -= 1.0;
        hi += 1.0;
    }
    bins = (size_t)floor(sqrt((double)n) + 0.5);
    bins = bins < 10 ? 10 : bins > 60 ? 60 : bins;
    width = (hi - lo) / (double)bins;
    count = calloc(bins, sizeof *count);
    if (count == NULL)
        return -1;
    for (i = 0; i < in->n; i++) {
        double r = in->modulus_after[i] - in->reference_nT[i];
        size_t b = (size_t)((r - lo) / width);
        if (!is_outlier(in, i))
            count[b < bins ? b : bins - 1]++;
    }
    for (i = 0; i < bins; i++)
        peak = (double)count[i] > peak ? (double)count[i] : peak;
    if (sd > 0.0 && (double)n * width / (sd * sqrt(2.0 * ANGLE_PI)) > peak)
        peak = (double)n * width / (sd * sqrt(2.0 * ANGLE_PI));
    a.left = PLOT_LEFT;
    a.top = top;
    a.width = PLOT_WIDTH;
    a.height = 220;
    a.x_min = lo - width;
    a.x_max = hi + width;
    a.y_min = 0.0;
    a.y_max = peak * 1.1 + 1.0;
    draw_axes(out, &a, "Residuals after correction: |B| corrected minus reference", "residual (nT)",
              "samples per bin", 0);
    for (i = 0; i < bins; i++) {
        double x0 = to_x(&a, lo + width * (double)i), x1 = to_x(&a, lo + width * (double)(i + 1));
        double y = to_y(&a, (double)count[i]);
        fprintf(out,
                "<rect x=\"%.2f\" y=\"%.2f\" width=\"%.2f\" height=\"%.2f\" fill=\"%s\" "
                "stroke=\"#ffffff\" stroke-width=\"0.5\"/>",
                x0, y, x1 - x0, to_y(&a, 0.0) - y, colour_histogram);
    }
    fputc('\n', out);
    if (sd > 0.0) {
        int k;
        fprintf(out, "<path fill=\"none\" stroke=\"%s\" stroke-width=\"2\" d=\"", colour_normal);
        for (k = 0; k <= 200; k++) {
            double x = a.x_min + (a.x_max - a.x_min) * k / 200.0, z = (x - mean) / sd;
            double y = (double)n * width * exp(-0.5 * z * z) / (sd * sqrt(2.0 * ANGLE_PI));
            fprintf(out, "%c%.2f %.2f", k == 0 ? 'M' : 'L', to_x(&a, x), to_y(&a, y));
        }
        fputs("\"/>\n", out);
    }
    if (in->n_outliers > 0)
        snprintf(label_bars, sizeof label_bars, "residuals (%zu samples; %zu outliers left out)", n,
                 in->n_outliers);
    else
        snprintf(label_bars, sizeof label_bars, "residuals (%zu samples)", n);
    snprintf(label_normal, sizeof label_normal, "normal, mean %.3g, sd %.3g nT", mean, sd);
    legend[0].colour = colour_histogram;
    legend[0].label = label_bars;
    legend[0].kind = 2;
    legend[1].colour = colour_normal;
    legend[1].label = label_normal;
    legend[1].kind = 0;
    draw_legend(out, &a, legend, sd > 0.0 ? 2 : 1);
    free(count);
    return 0;
}

/* Lambert's cylindrical equal-area projection: azimuth across, the z
 * component of the unit direction up. Equal areas on the sphere are equal
 * areas here, and the coverage cells are rectangles. */
static void map_panel(FILE *out, double top, const report_input *in)
{
    axes a;
    legend_entry legend[3];
    int hit[FLUXCAL_COVERAGE_CELLS] = {0}, c;
    size_t i, stride = in->n > MAX_MAP_POINTS ? (in->n + MAX_MAP_POINTS - 1) / MAX_MAP_POINTS : 1;
    char title[128];
    for (i = 0; i < in->n; i++) {
        double u[3];
        if (fluxcal_correct(in->params, in->raw + 3 * i, u) == FLUXCAL_OK &&
            (c = fluxcal_coverage_cell(u)) >= 0)
            hit[c] = 1;
    }
    a.left = PLOT_LEFT;
    a.top = top;
    a.width = PLOT_WIDTH;
    a.height = 290;
    a.x_min = 0.0;
    a.x_max = 360.0;
    a.y_min = -1.0;
    a.y_max = 1.0;
    snprintf(title, sizeof title,
             "Attitudes: field direction in the sensor frame (equal-area), coverage %.0f %%",
             100.0 * in->coverage);
    draw_axes(out, &a, title, "azimuth (deg)", "z component of the unit direction", 12);
    for (c = 0; c < FLUXCAL_COVERAGE_CELLS; c++) {
        double z0, z1, p0, p1;
        fluxcal_coverage_cell_bounds(c, &z0, &z1, &p0, &p1);
        fprintf(out,
                "<rect x=\"%.2f\" y=\"%.2f\" width=\"%.2f\" height=\"%.2f\" fill=\"%s\" "
                "stroke=\"#888888\" stroke-width=\"0.5\"/>",
                to_x(&a, angle_deg(p0)), to_y(&a, z1),
                to_x(&a, angle_deg(p1)) - to_x(&a, angle_deg(p0)), to_y(&a, z0) - to_y(&a, z1),
                hit[c] ? colour_covered : colour_empty);
    }
    fputc('\n', out);
    for (i = 0; i < in->n; i += stride) {
        double u[3], norm, phi;
        if (fluxcal_correct(in->params, in->raw + 3 * i, u) != FLUXCAL_OK)
            continue;
        norm = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
        if (!(norm > 0.0))
            continue;
        phi = angle_deg(atan2(u[1], u[0]));
        if (phi < 0.0)
            phi += 360.0;
        fprintf(out, "<circle cx=\"%.2f\" cy=\"%.2f\" r=\"2.2\" fill=\"%s\"/>", to_x(&a, phi),
                to_y(&a, u[2] / norm), colour_before);
        if ((i / stride) % 8 == 7)
            fputc('\n', out);
    }
    fputc('\n', out);
    legend[0].colour = colour_before;
    legend[0].label = "sample direction";
    legend[0].kind = 3;
    legend[1].colour = colour_covered;
    legend[1].label = "cell with samples";
    legend[1].kind = 2;
    legend[2].colour = colour_empty;
    legend[2].label = "cell without samples";
    legend[2].kind = 2;
    draw_legend(out, &a, legend, 3);
}

int report_write(FILE *out, const report_input *in)
{
    const int height = 1440;
    char label[128];
    fprintf(out,
            "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%d\" height=\"%d\" "
            "viewBox=\"0 0 %d %d\" font-family=\"DejaVu Sans, Helvetica, Arial, "
            "sans-serif\">\n",
            WIDTH, height, WIDTH, height);
    fputs("<title>fluxcal calibration report</title>\n<style>\n"
          ".title { font-size: 15px; font-weight: bold; fill: #222222; }\n"
          ".label { font-size: 13px; fill: #222222; }\n"
          ".tick { font-size: 11px; fill: #333333; }\n"
          ".grid { stroke: #e5e5e5; stroke-width: 1; }\n"
          "</style>\n<rect width=\"100%\" height=\"100%\" fill=\"#ffffff\"/>\n",
          out);
    fputs("<text x=\"20\" y=\"32\" font-size=\"22\" font-weight=\"bold\">fluxcal calibration "
          "report</text>\n<text x=\"20\" y=\"56\" class=\"label\">",
          out);
    text_escaped(out, in->input);
    fprintf(out, ": %zu samples; ", in->n);
    text_escaped(out, in->method);
    fputs("; reference: ", out);
    text_escaped(out, in->reference);
    fprintf(out,
            "</text>\n<text x=\"20\" y=\"76\" class=\"label\">modulus error RMS %.4g nT "
            "before, %.4g nT after correction; coverage %.0f %% of the sphere</text>\n",
            in->raw_rms_nT, in->residual_rms_nT, 100.0 * in->coverage);
    snprintf(label, sizeof label, "|B| before correction (RMS error %.4g nT)", in->raw_rms_nT);
    if (modulus_panel(out, 116, in, in->modulus_before, colour_before, "Modulus before correction",
                      label, 0) < 0)
        return -1;
    snprintf(label, sizeof label, "|B| after correction (RMS error %.4g nT)", in->residual_rms_nT);
    if (modulus_panel(out, 436, in, in->modulus_after, colour_after, "Modulus after correction",
                      label, 1) < 0)
        return -1;
    if (histogram_panel(out, 756, in) < 0)
        return -1;
    map_panel(out, 1076, in);
    fputs("</svg>\n", out);
    return 0;
}
