/* Interrupt-driven USART with ring buffers (STM32F4 USART: one data register, no FIFO).
 *
 * Receive: the RXNE interrupt moves each byte into the RX ring. A full ring stops the interrupt until
 * the reader makes room: QEMU then holds the sender back, real hardware overruns (ORE), and the
 * overruns are counted. Transmit: uart_write() queues bytes in the TX ring and "pumps" them,
 * writing the data register while TXE is set; what is left goes out from the TXE interrupt. On real
 * hardware the pump sends one byte or two and the interrupt the rest; in QEMU 7.2, whose USART
 * transmits instantly (TXE always reads 1), the pump sends everything at once and TXEIE is never set.
 */
#ifndef SAS_UART_H
#define SAS_UART_H

#include <stddef.h>
#include <stdint.h>

#define UART_RX_SIZE 2048u /* powers of two */
#define UART_TX_SIZE 2048u

struct uart {
    uint32_t base; /* USART register block */
    volatile uint32_t rx_head, rx_tail; /* free-running indices: head written by the ISR */
    volatile uint32_t tx_head, tx_tail; /* tail advanced by the pump */
    volatile uint32_t rx_overruns;
    uint8_t rx[UART_RX_SIZE];
    uint8_t tx[UART_TX_SIZE];
};

/* 8N1, receive interrupt on; the board enables the IRQ in the NVIC and routes the pins. */
void uart_init(struct uart *u, uint32_t base, uint32_t brr);
/* The USART's interrupt handler body. */
void uart_isr(struct uart *u);
/* Runs the receive side when a byte waits without its interrupt (see uart.c); any context. */
void uart_rx_poll(struct uart *u);
/* One consumer (the main loop, or one ISR). */
size_t uart_read(struct uart *u, uint8_t *buf, size_t max);
size_t uart_rx_count(const struct uart *u);
/* Any context (interrupts are masked while bytes are queued). */
size_t uart_tx_free(const struct uart *u);
size_t uart_write(struct uart *u, const uint8_t *buf, size_t n);

/* The bridge's host link, defined by the board; hal_uart_*() in uart.c use it. */
extern struct uart board_host_uart;

#endif
