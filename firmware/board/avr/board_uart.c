/* USART0 at 1,000,000 baud (U2X, UBRR = 1, exact at 16 MHz) with interrupt-driven ring buffers. */
#include <avr/interrupt.h>
#include <avr/io.h>

#include "gs_board.h"
#include "gs_hal.h"

#define RX_SIZE 256   /* 2.5 ms of line at 1 Mbaud: more than the longest main-loop pass */
#define TX_SIZE 512   /* a reply plus several telemetry frames */

static volatile uint8_t rx_buf[RX_SIZE];
static volatile uint8_t rx_head, rx_tail;   /* 8-bit indices wrap by themselves at 256 */
static volatile uint8_t tx_buf[TX_SIZE];
static volatile uint16_t tx_head, tx_tail;

void gs_board_uart_init(void)
{
    UBRR0 = 1;
    UCSR0A = (uint8_t)(1 << U2X0);
    UCSR0C = (uint8_t)((1 << UCSZ01) | (1 << UCSZ00));
    /* The transmitter stays enabled for good (simavr 1.6 loses UDRE when TXEN is cleared). */
    UCSR0B = (uint8_t)((1 << RXEN0) | (1 << TXEN0) | (1 << RXCIE0));
}

ISR(USART0_RX_vect)
{
    uint8_t b = UDR0;
    uint8_t next = (uint8_t)(rx_head + 1);
    if (next != rx_tail) { /* a full buffer drops the byte; the frame CRC then rejects the frame */
        rx_buf[rx_head] = b;
        rx_head = next;
    }
}

ISR(USART0_UDRE_vect)
{
    if (tx_tail == tx_head) {
        UCSR0B &= (uint8_t)~(1 << UDRIE0);
        return;
    }
    UDR0 = tx_buf[tx_tail];
    tx_tail = (uint16_t)((tx_tail + 1) % TX_SIZE);
}

int16_t gs_board_uart_getc(void)
{
    if (rx_tail == rx_head)
        return -1;
    uint8_t b = rx_buf[rx_tail];
    rx_tail = (uint8_t)(rx_tail + 1);
    return b;
}

uint16_t gs_hal_tx_free(void)
{
    uint16_t head, tail;
    cli();
    head = tx_head;
    tail = tx_tail;
    sei();
    return (uint16_t)((tail + TX_SIZE - head - 1) % TX_SIZE);
}

uint8_t gs_hal_tx(const uint8_t *data, uint8_t len)
{
    if (gs_hal_tx_free() < len)
        return 0;
    uint16_t head = tx_head; /* only this function moves the head */
    for (uint8_t i = 0; i < len; i++) {
        tx_buf[head] = data[i];
        head = (uint16_t)((head + 1) % TX_SIZE);
    }
    cli();
    tx_head = head;
    UCSR0B |= (uint8_t)(1 << UDRIE0);
    sei();
    return 1;
}
