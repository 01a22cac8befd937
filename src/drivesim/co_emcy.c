/* co_emcy.c — EMCY producer with the error register 0x1001 and the
 * pre-defined error field 0x1003 (CiA 301 7.2.7): an error is recorded in
 * both and announced in one frame (code, register, 5 bytes manufacturer
 * specific, here zero); a fault reset clears the register and announces
 * code 0x0000.
 *
 * The register's class bits follow the code's class (CiA 301 table 47):
 * current 0x2xxx, voltage 0x3xxx, temperature 0x4xxx, communication 0x8xxx
 * (0x86xx is the device profile's, CiA 402 following error); anything else
 * is manufacturer specific. */
#include "prs_co_slave.h"

#include <string.h>

void prs_emcy_producer_init(prs_emcy_producer *p, uint8_t id) {
  memset(p, 0, sizeof *p);
  p->id = id;
}

uint8_t prs_emcy_register_bits(uint16_t code) {
  uint8_t r = 0x01; /* generic */
  switch (code >> 12) {
  case 2: r |= 0x02; break;
  case 3: r |= 0x04; break;
  case 4: r |= 0x08; break;
  case 8: r |= (code >> 8) == 0x86 ? 0x20 : 0x10; break;
  default: r |= 0x80; break;
  }
  return r;
}

void prs_emcy_frame(const prs_emcy_producer *p, uint16_t code, prs_can_frame *f) {
  *f = (prs_can_frame){0};
  f->id = prs_cob_emcy(p->id);
  f->len = 8;
  f->data[0] = (uint8_t)code;
  f->data[1] = (uint8_t)(code >> 8);
  f->data[2] = p->reg;
}

void prs_emcy_raise(prs_emcy_producer *p, uint16_t code, prs_can_frame *f) {
  p->reg |= prs_emcy_register_bits(code);
  memmove(&p->field[1], &p->field[0], 7 * sizeof p->field[0]);
  p->field[0] = code;
  if (p->n < 8) p->n++;
  prs_emcy_frame(p, code, f);
}

void prs_emcy_reset(prs_emcy_producer *p, prs_can_frame *f) {
  p->reg = 0;
  prs_emcy_frame(p, 0x0000, f);
}
