/* SPDX-License-Identifier: GPL-3.0-or-later */
/* CBLAS's error report, for a libfluxcal with GSL linked in statically
 * (FLUXCAL_GSL_STATIC, the Python wheel's build). BLAS lets a program supply
 * its own xerbla; libgslcblas.a's prints to stderr and aborts, which the
 * core must never do (and Debian builds that one object without -fPIC, so it
 * cannot go into a shared library). The core checks every dimension before
 * GSL sees it, so this is never reached; if it were, the call that reached it
 * returns without a result, as the core's rules ask. */
#include "internal.h"

void cblas_xerbla(int p, const char *rout, const char *form, ...);

void cblas_xerbla(int p, const char *rout, const char *form, ...)
{
    (void)p;
    (void)rout;
    (void)form;
}
