/* SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef FLUXCAL_WORKSPACE_H
#define FLUXCAL_WORKSPACE_H

/* fluxcal never allocates. Objects that need memory (the filter, the batch
 * fit, the simulator) are laid out in a buffer the caller provides:
 *
 *     size_t size = fluxcal_ekf_workspace_size();
 *     ... obtain size bytes aligned to FLUXCAL_WORKSPACE_ALIGNMENT ...
 *     fluxcal_ekf *ekf;
 *     int rc = fluxcal_ekf_init(buf, size, &opts, &ekf);
 *
 * A static `double buf[N]` or anything from malloc() is suitably aligned.
 * The handle points into the buffer: it needs no freeing and is valid for as
 * long as the buffer is; a buffer may be copied to clone the object only
 * through a fresh init. */
#define FLUXCAL_WORKSPACE_ALIGNMENT 8

#endif
