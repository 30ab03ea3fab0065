/* Arduino Mega 2560 pin numbers -> ATmega2560 port and bit, and the simavr
 * plumbing to read and drive those pins.
 *
 * The table follows the Arduino core's variants/mega/pins_arduino.h; the test
 * tests/hil/test_pinmap.py cross-checks it against that file (`eeec-avr
 * --pinmap` prints it), so a typo here cannot go unnoticed.
 */
#include <stdlib.h>
#include <string.h>

#include "avr_ioport.h"
#include "sim_io.h"

#include "harness.h"

static const mega_pin_t PINS[MEGA_NUM_PINS] = {
    /* D0-D13 */
    {'E', 0}, {'E', 1}, {'E', 4}, {'E', 5}, {'G', 5}, {'E', 3}, {'H', 3},
    {'H', 4}, {'H', 5}, {'H', 6}, {'B', 4}, {'B', 5}, {'B', 6}, {'B', 7},
    /* D14-D21 (serial 3, 2, 1, I2C) */
    {'J', 1}, {'J', 0}, {'H', 1}, {'H', 0}, {'D', 3}, {'D', 2}, {'D', 1}, {'D', 0},
    /* D22-D29 */
    {'A', 0}, {'A', 1}, {'A', 2}, {'A', 3}, {'A', 4}, {'A', 5}, {'A', 6}, {'A', 7},
    /* D30-D37 */
    {'C', 7}, {'C', 6}, {'C', 5}, {'C', 4}, {'C', 3}, {'C', 2}, {'C', 1}, {'C', 0},
    /* D38-D41 */
    {'D', 7}, {'G', 2}, {'G', 1}, {'G', 0},
    /* D42-D49 */
    {'L', 7}, {'L', 6}, {'L', 5}, {'L', 4}, {'L', 3}, {'L', 2}, {'L', 1}, {'L', 0},
    /* D50-D53 (SPI) */
    {'B', 3}, {'B', 2}, {'B', 1}, {'B', 0},
    /* D54-D61 = A0-A7 */
    {'F', 0}, {'F', 1}, {'F', 2}, {'F', 3}, {'F', 4}, {'F', 5}, {'F', 6}, {'F', 7},
    /* D62-D69 = A8-A15 */
    {'K', 0}, {'K', 1}, {'K', 2}, {'K', 3}, {'K', 4}, {'K', 5}, {'K', 6}, {'K', 7},
};

const mega_pin_t *mega_pin(int pin)
{
    return (pin >= 0 && pin < MEGA_NUM_PINS) ? &PINS[pin] : NULL;
}

int mega_pin_int(int pin)
{
    /* the Mega's attachInterrupt() numbering aside, these are the INTn lines */
    switch (pin) {
    case 21: return 0;
    case 20: return 1;
    case 19: return 2;
    case 18: return 3;
    case 2: return 4;
    case 3: return 5;
    default: return -1;
    }
}

avr_irq_t *mega_pin_irq(avr_t *avr, int pin)
{
    const mega_pin_t *p = mega_pin(pin);
    if (!p)
        return NULL;
    return avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(p->port), p->bit);
}

static avr_ioport_t *find_port(avr_t *avr, char name);

int mega_pin_level(avr_t *avr, int pin, int idle)
{
    /* called on every port write: read the registers directly rather than
     * through an ioctl, which walks every I/O module */
    static avr_ioport_t *ports[12];
    const mega_pin_t *p = mega_pin(pin);
    if (!p)
        return 0;
    avr_ioport_t **io = &ports[p->port - 'A'];
    if (!*io && !(*io = find_port(avr, p->port)))
        return 0;
    if (!((avr->data[(*io)->r_ddr] >> p->bit) & 1))
        return idle ? 1 : 0;
    return (avr->data[(*io)->r_port] >> p->bit) & 1;
}

int mega_check_pin(const char *signal, int pin, char port, int bit)
{
    const mega_pin_t *p = mega_pin(pin);
    if (!p) {
        warn("pins.h: %s_PIN is %d, not an Arduino Mega pin (0..%d)", signal, pin,
             MEGA_NUM_PINS - 1);
        return -1;
    }
    if (p->port != port || p->bit != bit) {
        warn("pins.h: %s_PIN %d is P%c%d on the Mega, but %s_PORT/_BIT say P%c%d", signal, pin,
             p->port, p->bit, signal, port, bit);
        return -1;
    }
    return 0;
}

/* external (board-side) levels of the pins we drive, per port 'A'..'L' */
static uint8_t ext_mask[12], ext_value[12];

void mega_drive_pin(avr_t *avr, int pin, int level)
{
    const mega_pin_t *p = mega_pin(pin);
    if (!p)
        return;
    int i = p->port - 'A';
    ext_mask[i] |= (uint8_t)(1u << p->bit);
    if (level)
        ext_value[i] |= (uint8_t)(1u << p->bit);
    else
        ext_value[i] &= (uint8_t)~(1u << p->bit);
    avr_ioport_external_t ext = {.name = (unsigned char)p->port, .mask = ext_mask[i],
                                 .value = ext_value[i]};
    avr_ioctl(avr, AVR_IOCTL_IOPORT_SET_EXTERNAL(p->port), &ext);
    avr_raise_irq(mega_pin_irq(avr, pin), level ? 1 : 0);
}

/* ---- register write watches ------------------------------------------- */

typedef struct watch {
    avr_t *avr;
    reg_watch_cb cb;
    void *param;
} watch_t;

static void watch_notify(avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)value;
    watch_t *w = param;
    w->cb(w->avr, w->param);
}

void watch_register(avr_t *avr, uint16_t addr, reg_watch_cb cb, void *param)
{
    /* simavr raises the "all bits" IRQ of a data-space register after every
     * write to it, once the register's own handler has stored the value */
    watch_t *w = calloc(1, sizeof *w);
    if (!w)
        abort();
    w->avr = avr;
    w->cb = cb;
    w->param = param;
    avr_irq_register_notify(avr_iomem_getirq(avr, addr, NULL, AVR_IOMEM_IRQ_ALL),
                            watch_notify, w);
}

static avr_ioport_t *find_port(avr_t *avr, char name)
{
    for (avr_io_t *io = avr->io_port; io; io = io->next)
        if (io->kind && !strcmp(io->kind, "port") && ((avr_ioport_t *)io)->name == name)
            return (avr_ioport_t *)io;
    return NULL;
}

int mega_port_regs(avr_t *avr, int pin, uint16_t *port, uint16_t *ddr, uint16_t *pinr)
{
    const mega_pin_t *p = mega_pin(pin);
    avr_ioport_t *io = p ? find_port(avr, p->port) : NULL;
    if (!io)
        return -1;
    if (port)
        *port = io->r_port;
    if (ddr)
        *ddr = io->r_ddr;
    if (pinr)
        *pinr = io->r_pin;
    return 0;
}

void mega_watch_port(avr_t *avr, int pin, reg_watch_cb cb, void *param)
{
    const mega_pin_t *p = mega_pin(pin);
    avr_ioport_t *port = p ? find_port(avr, p->port) : NULL;
    if (!port) {
        warn("no I/O port for pin %d", pin);
        return;
    }
    /* a PINx toggle write re-writes PORTx through the port module, which
     * raises the PORTx IRQ too, so PORT and DDR cover every change */
    watch_register(avr, port->r_port, cb, param);
    watch_register(avr, port->r_ddr, cb, param);
}
