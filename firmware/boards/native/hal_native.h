/* What the native board's test driver can set and read. */
#ifndef SAS_HAL_NATIVE_H
#define SAS_HAL_NATIVE_H

#include "hal.h"

struct native_board {
    uint32_t now_us;
    int32_t arm_count, drum_count;
    int16_t meas_ma;
    bool meas_follows; /* the measured current is the applied one */
    bool estop, amp_fault;
    bool amp_known, amp_enabled;
    uint16_t amp_ma;
    size_t tx_capacity, tx_used; /* the UART's free space; the driver drains it */
    bool log_events;
};

extern struct native_board native;

#endif
