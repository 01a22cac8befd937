/* describe.c — one CANopen frame in words, for reading candump logs offline
 * and for traces: "SDO node 1 -> upload request 0x1000:00", "TPDO1 node 3
 * 37 16 00 00", "EMCY node 2 0x2310 overcurrent (register 0x03)". It only
 * interprets the predefined connection set (CiA 301 default COB-IDs), as a
 * bus analyser does without the devices' configuration. */
#include "prs_canopen.h"

#include <stdarg.h>
#include <string.h>

static size_t add(char *b, size_t cap, size_t n, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
static size_t add(char *b, size_t cap, size_t n, const char *fmt, ...) {
  if (n >= cap) return n;
  va_list ap;
  va_start(ap, fmt);
  int k = vsnprintf(b + n, cap - n, fmt, ap);
  va_end(ap);
  return k > 0 ? n + (size_t)k : n;
}

static size_t hexbytes(char *b, size_t cap, size_t n, const prs_can_frame *f, int from) {
  for (int i = from; i < f->len && i < 8; i++) n = add(b, cap, n, "%s%02X", i > from ? " " : "", f->data[i]);
  return n;
}

static size_t sdo(char *b, size_t cap, size_t n, const prs_can_frame *f, int from_server) {
  if (f->len < 8) return add(b, cap, n, "malformed (%u bytes)", f->len);
  uint8_t cs = f->data[0];
  uint16_t ix = (uint16_t)(f->data[1] | f->data[2] << 8);
  uint8_t sb = f->data[3];
  uint32_t v = (uint32_t)f->data[4] | (uint32_t)f->data[5] << 8 | (uint32_t)f->data[6] << 16 | (uint32_t)f->data[7] << 24;
  int ccs = cs >> 5;
  if (cs == 0x80) return add(b, cap, n, "abort 0x%04X:%02X 0x%08X %s", ix, sb, (unsigned)v, prs_sdo_abort_text(v));
  if (!from_server) {
    switch (ccs) {
    case 1:
      if (cs & 2) {
        int len = (cs & 1) ? 4 - ((cs >> 2) & 3) : 4;
        n = add(b, cap, n, "download 0x%04X:%02X = ", ix, sb);
        prs_can_frame g = *f;
        g.len = (uint8_t)(4 + len);
        return hexbytes(b, cap, n, &g, 4);
      }
      return add(b, cap, n, "download 0x%04X:%02X segmented, %u bytes", ix, sb, (cs & 1) ? (unsigned)v : 0u);
    case 0: {
      int k = 7 - ((cs >> 1) & 7);
      n = add(b, cap, n, "download segment t=%d%s: ", (cs >> 4) & 1, (cs & 1) ? " last" : "");
      prs_can_frame g = *f;
      g.len = (uint8_t)(1 + k);
      return hexbytes(b, cap, n, &g, 1);
    }
    case 2: return add(b, cap, n, "upload request 0x%04X:%02X", ix, sb);
    case 3: return add(b, cap, n, "upload segment request t=%d", (cs >> 4) & 1);
    default: return add(b, cap, n, "command specifier 0x%02X (not expedited/segmented)", cs);
    }
  }
  switch (ccs) {
  case 3: return add(b, cap, n, "download response 0x%04X:%02X", ix, sb);
  case 1: return add(b, cap, n, "download segment response t=%d", (cs >> 4) & 1);
  case 2:
    if (cs & 2) {
      int len = (cs & 1) ? 4 - ((cs >> 2) & 3) : 4;
      n = add(b, cap, n, "upload 0x%04X:%02X = ", ix, sb);
      prs_can_frame g = *f;
      g.len = (uint8_t)(4 + len);
      n = hexbytes(b, cap, n, &g, 4);
      if (len == 4) n = add(b, cap, n, " (%u)", (unsigned)v);
      else if (len == 2) n = add(b, cap, n, " (%u)", (unsigned)(v & 0xFFFF));
      return n;
    }
    return add(b, cap, n, "upload 0x%04X:%02X segmented, %u bytes", ix, sb, (cs & 1) ? (unsigned)v : 0u);
  case 0: {
    int k = 7 - ((cs >> 1) & 7);
    n = add(b, cap, n, "upload segment t=%d%s: ", (cs >> 4) & 1, (cs & 1) ? " last" : "");
    prs_can_frame g = *f;
    g.len = (uint8_t)(1 + k);
    return hexbytes(b, cap, n, &g, 1);
  }
  default: return add(b, cap, n, "command specifier 0x%02X", cs);
  }
}

int prs_co_describe(const prs_can_frame *f, char *b, size_t cap) {
  size_t n = 0;
  if (!cap) return 0;
  b[0] = 0;
  if (f->id & PRS_CAN_ERR) return prs_can_errframe_text(f, b, cap);
  if (f->id & PRS_CAN_EFF) return (int)add(b, cap, n, "extended frame %08X (not CANopen)", (unsigned)(f->id & PRS_CAN_EFF_MASK));
  uint32_t id = f->id & PRS_CAN_SFF_MASK;
  unsigned node = prs_cob_node(id), fn = prs_cob_function(id);
  if (f->id & PRS_CAN_RTR) return (int)add(b, cap, n, "remote request %03X", (unsigned)id);
  if (id == PRS_CO_NMT) {
    if (f->len < 2) return (int)add(b, cap, n, "NMT malformed (%u bytes)", f->len);
    const char *c = f->data[0] == PRS_NMT_START ? "start" : f->data[0] == PRS_NMT_STOP ? "stop" : f->data[0] == PRS_NMT_PREOP ? "pre-operational"
                  : f->data[0] == PRS_NMT_RESET ? "reset node" : f->data[0] == PRS_NMT_RESET_COMM ? "reset communication" : "unknown command";
    if (f->data[1]) return (int)add(b, cap, n, "NMT %s node %u", c, f->data[1]);
    return (int)add(b, cap, n, "NMT %s all nodes", c);
  }
  if (id == PRS_CO_SYNC) return (int)(f->len ? add(b, cap, n, "SYNC counter %u", f->data[0]) : add(b, cap, n, "SYNC"));
  if (id == 0x100) return (int)add(b, cap, n, "TIME");
  if (fn == PRS_CO_EMCY) {
    prs_emcy em;
    if (prs_emcy_decode(f, &em, NULL)) return (int)add(b, cap, n, "EMCY node %u malformed (%u bytes)", node, f->len);
    return (int)add(b, cap, n, "EMCY node %u 0x%04X %s (register 0x%02X)", node, em.code, prs_emcy_text(em.code), em.reg);
  }
  if (fn >= PRS_CO_TPDO(1) && fn <= PRS_CO_RPDO(4)) {
    int tx = (fn & 0x80) != 0;
    int num = (int)((fn - (tx ? PRS_CO_TPDO(1) : PRS_CO_RPDO(1))) / 0x100) + 1;
    n = add(b, cap, n, "%cPDO%d node %u", tx ? 'T' : 'R', num, node);
    if (f->len) n = add(b, cap, n, " ");
    return (int)hexbytes(b, cap, n, f, 0);
  }
  if (fn == PRS_CO_SDO_TX) return (int)sdo(b, cap, add(b, cap, n, "SDO node %u -> ", node), f, 1);
  if (fn == PRS_CO_SDO_RX) return (int)sdo(b, cap, add(b, cap, n, "SDO -> node %u ", node), f, 0);
  if (fn == PRS_CO_HEARTBEAT) {
    if (f->len < 1) return (int)add(b, cap, n, "heartbeat node %u malformed", node);
    return (int)add(b, cap, n, "%s node %u%s%s", f->data[0] == 0 ? "boot-up" : "heartbeat", node, f->data[0] ? " " : "",
                    f->data[0] ? prs_nmt_state_name(f->data[0] & 0x7F) : "");
  }
  if (id == 0x7E4 || id == 0x7E5) return (int)add(b, cap, n, "LSS");
  return (int)add(b, cap, n, "%03X (not in the predefined connection set)", (unsigned)id);
}
