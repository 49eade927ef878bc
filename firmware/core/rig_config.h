/* The rig's constants the bridge reports in HELLO_REPLY and enforces. They describe the INTECO SAS rig as
 * shipped and match the host's emulator (rig/emulator, models/sensors.py): a build for another rig passes
 * -D overrides, e.g. make CFLAGS_EXTRA=-DSAS_CURRENT_LIMIT_MA=800. */
#ifndef SAS_RIG_CONFIG_H
#define SAS_RIG_CONFIG_H

/* Firmware version in HELLO_REPLY: major in the high byte, minor in the low one (1.0). */
#ifndef SAS_FIRMWARE_VERSION
#define SAS_FIRMWARE_VERSION 0x0100u
#endif
/* Arm and drum encoder counts per revolution (quadrature counts, x4). */
#ifndef SAS_ENCODER_COUNTS_PER_REV
#define SAS_ENCODER_COUNTS_PER_REV 4096u
#endif
#ifndef SAS_DRUM_COUNTS_PER_REV
#define SAS_DRUM_COUNTS_PER_REV 4096u
#endif
/* The amplifier's range is 0..SAS_CURRENT_LIMIT_MA; commands above it are clamped. */
#ifndef SAS_CURRENT_LIMIT_MA
#define SAS_CURRENT_LIMIT_MA 1000u
#endif
/* A measured coil current above this forces 0 A (OVERCURRENT): the limit plus the amplifier's overshoot. */
#ifndef SAS_OVERCURRENT_MA
#define SAS_OVERCURRENT_MA 1500u
#endif
#ifndef SAS_WATCHDOG_TIMEOUT_MS
#define SAS_WATCHDOG_TIMEOUT_MS 50u
#endif
/* STATUS goes out at this period, and at once on every change of status or fault. */
#ifndef SAS_STATUS_PERIOD_MS
#define SAS_STATUS_PERIOD_MS 100u
#endif

#endif
