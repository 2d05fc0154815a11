/* SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef FLUXCAL_FLUXCAL_H
#define FLUXCAL_FLUXCAL_H

/* fluxcal: calibration of three-axis fluxgate magnetometers.
 * Include this umbrella header; the pieces are documented in each file. */

#include "version.h"
#include "status.h"
#include "workspace.h"
#include "model.h"
#include "coverage.h"
#include "ekf.h"
#include "fit.h"
#include "calibration.h"
#include "calibrate.h"
#include "sim.h"
#include "geomag.h"
#include "reference.h"
#include "vector.h"
#include "thermal.h"
#include "layout.h"

#endif
