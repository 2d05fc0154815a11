/* SPDX-License-Identifier: GPL-3.0-or-later */
#include <stdio.h>

#include <fluxcal/device.h>

#include "cli.h"

static void print_device(void *context, const char *uri, const char *description)
{
    (void)context;
    printf("%-24s  %s\n", uri, description);
}

static int run_devices(const cli_command *self, const cli_args *args)
{
    (void)self;
    (void)args;
    fluxcal_device_enumerate(print_device, NULL);
    return CLI_OK; /* main checks that standard output took it */
}

static const cli_option devices_options[] = {{NULL, NULL, NULL}};

const cli_command cli_cmd_devices = {
    "devices",
    "list the devices fluxcal can read",
    "",
    "Lists every device the back-ends can see, one per line: the URI to give\n"
    "'acquire --device', then a description. The simulator 'sim' is always there.",
    devices_options,
    0,
    run_devices};
