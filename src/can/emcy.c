/* emcy.c — EMCY frame decoding and error-code text (CiA 301 standard codes,
 * CiA 402 / EPOS4 drive codes, and the class of anything else), so that a
 * drive's emergency reaches the engineer as words, not hex. Every code
 * prsh-drivesim raises has a text of its own here (tests/can/
 * test_emcy_texts.lua reads them out of src/drivesim and checks). */
#include "prs_canopen.h"

#include <string.h>

static const struct {
  uint16_t code;
  const char *text;
} codes[] = {
    {0x0000, "error reset or no error"},
    {0x1000, "generic error"},
    {0x2310, "overcurrent"},
    {0x3210, "overvoltage"},
    {0x3220, "undervoltage"},
    {0x4210, "overtemperature"},
    {0x5113, "logic supply voltage too low"},
    {0x6100, "internal software error"},
    {0x7320, "position sensor error"},
    {0x8100, "communication error (generic)"}, /* CiA 301; prsh-drivesim: an NMT command took it out of operational while enabled */
    {0x8110, "CAN overrun (objects lost)"},
    {0x8120, "CAN in error passive mode"},
    {0x8130, "life guard or heartbeat error"},
    {0x8140, "recovered from bus-off"},
    {0x8150, "CAN-ID collision"},
    {0x81FD, "CAN bus-off"},
    {0x8210, "PDO not processed due to length error"},
    {0x8220, "PDO length exceeded"},
    {0x8240, "unexpected SYNC data length"},
    {0x8250, "RPDO timeout"},
    {0x8611, "following error"},
    /* CiA 402 (IEC 61800-7-201) error code table: 0x8612 "reference limit".
     * That it means the software position limit 0x607D (a position past
     * it, or a target outside it refused) is prsh-drivesim's choice, as
     * it is of most drives; a real drive's manual says what it flags. */
    {0x8612, "reference limit (software position limit 0x607D)"},
    {0xFF00, "device specific"},
    /* device specific, so a real drive's 0xFF01 means what its vendor says */
    {0xFF01, "device specific (prsh-drivesim: its simulated plant failed)"},
};

const char *prs_emcy_text(uint16_t code) {
  for (size_t i = 0; i < sizeof codes / sizeof codes[0]; i++)
    if (codes[i].code == code) return codes[i].text;
  switch (code >> 12) {
  case 0x1: return "generic error (class 0x1000)";
  case 0x2: return "current (class 0x2000)";
  case 0x3: return "voltage (class 0x3000)";
  case 0x4: return "temperature (class 0x4000)";
  case 0x5: return "device hardware (class 0x5000)";
  case 0x6: return "device software (class 0x6000)";
  case 0x7: return "additional modules (class 0x7000)";
  case 0x8: return "monitoring / communication (class 0x8000)";
  case 0x9: return "external error (class 0x9000)";
  case 0xF: return "device specific (class 0xF000)";
  default: return "unknown error class";
  }
}

int prs_emcy_register_text(uint8_t reg, char *buf, size_t cap) {
  static const char *const bits[8] = {"generic", "current", "voltage", "temperature", "communication", "device profile", "reserved", "manufacturer"};
  size_t n = 0;
  if (cap) buf[0] = 0;
  for (int i = 0; i < 8; i++)
    if (reg & (1u << i)) {
      int k = snprintf(buf + n, n < cap ? cap - n : 0, "%s%s", n ? ", " : "", bits[i]);
      if (k > 0) n += (size_t)k;
      if (n >= cap) break;
    }
  if (!reg && cap) snprintf(buf, cap, "none");
  return (int)n;
}

int prs_emcy_decode(const prs_can_frame *f, prs_emcy *out, prs_can_err *e) {
  memset(out, 0, sizeof *out);
  uint32_t id = f->id & PRS_CAN_SFF_MASK;
  if ((f->id & (PRS_CAN_EFF | PRS_CAN_RTR | PRS_CAN_ERR)) || id <= PRS_CO_EMCY || id > PRS_CO_EMCY + 0x7Fu)
    return prs_can_fail(e, PRS_CAN_EINVAL, "frame %03X is not an EMCY (0x081..0x0FF)", (unsigned)id);
  if (f->len != 8)
    return prs_can_fail(e, PRS_CAN_EPROTO, "node %u: EMCY of %u bytes (CiA 301 EMCY frames have 8)", prs_cob_node(id), f->len);
  out->code = (uint16_t)(f->data[0] | f->data[1] << 8);
  out->reg = f->data[2];
  memcpy(out->msef, f->data + 3, 5);
  out->t = f->t;
  return 0;
}
