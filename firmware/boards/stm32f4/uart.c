/* Ring-buffered USART driver (see uart.h) and the HAL's host UART functions on top of it. */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "hal.h"
#include "stm32f4.h"
#include "uart.h"

#define RX_MASK (UART_RX_SIZE - 1u)
#define TX_MASK (UART_TX_SIZE - 1u)
_Static_assert((UART_RX_SIZE & RX_MASK) == 0u && (UART_TX_SIZE & TX_MASK) == 0u, "ring sizes: powers of 2");

void uart_init(struct uart *u, uint32_t base, uint32_t brr)
{
    u->base = base;
    u->rx_head = u->rx_tail = 0u;
    u->tx_head = u->tx_tail = 0u;
    u->rx_overruns = 0u;
    USART_CR1(base) = 0u;
    USART_CR2(base) = 0u; /* 1 stop bit */
    USART_CR3(base) = 0u; /* no flow control */
    USART_BRR(base) = brr;
    USART_CR1(base) = USART_CR1_UE | USART_CR1_TE | USART_CR1_RE | USART_CR1_RXNEIE; /* 8 data bits, no parity */
}

/* Interrupts masked or in the USART's ISR. */
static void tx_pump(struct uart *u)
{
    uint32_t tail = u->tx_tail;
    while (tail != u->tx_head && (USART_SR(u->base) & USART_SR_TXE)) {
        USART_DR(u->base) = u->tx[tail & TX_MASK];
        tail++;
    }
    u->tx_tail = tail;
    if (tail != u->tx_head) {
        USART_CR1(u->base) |= USART_CR1_TXEIE;
    } else {
        USART_CR1(u->base) &= ~USART_CR1_TXEIE;
    }
}

/* Receive while RXNE stays set: in QEMU, reading DR can hand over the next byte at once (a chardev with
 * mux=on delivers its buffered input from inside the read) and then drops the interrupt line, so a
 * handler that took one byte per interrupt would leave that byte unread with no interrupt to come
 * (uart_rx_poll(), from the tick and hal_idle, collects what is left after the bound). On real hardware
 * the loop ends after one byte: the next is 10 us away. */
#define RX_BYTES_PER_IRQ 64u

void uart_isr(struct uart *u)
{
    for (uint32_t n = 0; n < RX_BYTES_PER_IRQ; n++) {
        uint32_t sr = USART_SR(u->base);
        if (!(sr & (USART_SR_RXNE | USART_SR_ORE))) {
            break;
        }
        uint32_t head = u->rx_head;
        if (head - u->rx_tail >= UART_RX_SIZE) {
            /* Ring full: leave the byte in DR and stop the interrupt until uart_read() makes room. In
             * QEMU that holds the host back (the USART takes no byte while RXNE is set): nothing is lost.
             * On real hardware the next byte overruns the USART (ORE, counted when it is read). */
            USART_CR1(u->base) &= ~USART_CR1_RXNEIE;
            break;
        }
        uint8_t byte = (uint8_t)USART_DR(u->base); /* SR then DR: clears RXNE and ORE */
        if (sr & USART_SR_ORE) {
            u->rx_overruns = u->rx_overruns + 1u; /* bytes after this one were lost in the USART */
        }
        u->rx[head & RX_MASK] = byte;
        compiler_barrier();
        u->rx_head = head + 1u;
    }
    if (USART_CR1(u->base) & USART_CR1_TXEIE) {
        tx_pump(u);
    }
}

void uart_rx_poll(struct uart *u)
{
    uint32_t primask = irq_save();
    if (USART_SR(u->base) & (USART_SR_RXNE | USART_SR_ORE)) {
        uart_isr(u);
    }
    irq_restore(primask);
}

size_t uart_rx_count(const struct uart *u)
{
    return (size_t)(u->rx_head - u->rx_tail);
}

size_t uart_read(struct uart *u, uint8_t *buf, size_t max)
{
    uint32_t tail = u->rx_tail;
    size_t n = (size_t)(u->rx_head - tail);
    if (n > max) {
        n = max;
    }
    compiler_barrier();
    for (size_t i = 0; i < n; i++) {
        buf[i] = u->rx[(tail + i) & RX_MASK];
    }
    compiler_barrier();
    u->rx_tail = tail + (uint32_t)n;
    if (n > 0u && !(USART_CR1(u->base) & USART_CR1_RXNEIE)) {
        uint32_t primask = irq_save();
        USART_CR1(u->base) |= USART_CR1_RXNEIE; /* room again: the waiting byte interrupts at once */
        irq_restore(primask);
    }
    return n;
}

size_t uart_tx_free(const struct uart *u)
{
    return (size_t)(UART_TX_SIZE - (u->tx_head - u->tx_tail));
}

size_t uart_write(struct uart *u, const uint8_t *buf, size_t n)
{
    uint32_t primask = irq_save();
    size_t free = uart_tx_free(u);
    if (n > free) {
        n = free;
    }
    uint32_t head = u->tx_head;
    for (size_t i = 0; i < n; i++) {
        u->tx[(head + i) & TX_MASK] = buf[i];
    }
    compiler_barrier();
    u->tx_head = head + (uint32_t)n;
    tx_pump(u);
    irq_restore(primask);
    return n;
}

/* ---- the HAL's host UART ----------------------------------------------------------------------- */
size_t hal_uart_read(uint8_t *buf, size_t max)
{
    return uart_read(&board_host_uart, buf, max);
}

size_t hal_uart_tx_free(void)
{
    return uart_tx_free(&board_host_uart);
}

size_t hal_uart_write(const uint8_t *buf, size_t n)
{
    return uart_write(&board_host_uart, buf, n);
}

uint32_t hal_uart_rx_overruns(void)
{
    return board_host_uart.rx_overruns;
}
