/* The bridge's main loop, the same on every board: host bytes as they come, one tick per timer period. */
#include "bridge.h"
#include "hal.h"

static bridge_t bridge; /* static: no heap, and its size shows in the RAM figure */

int main(void)
{
    hal_init(); /* amplifier disabled at 0 mA before anything else */
    bridge_config_t cfg = bridge_default_config();
    bridge_init(&bridge, &cfg);
    for (;;) {
        uint8_t chunk[64];
        size_t n;
        while ((n = hal_uart_read(chunk, sizeof chunk)) > 0) {
            bridge_receive(&bridge, chunk, n, hal_time_us());
        }
        uint32_t missed = 0;
        if (hal_tick_take(&missed)) {
            bridge_tick(&bridge, hal_time_us(), missed);
        } else {
            hal_idle();
        }
    }
}
