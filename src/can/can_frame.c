/* can_frame.c — frame text (cansend/candump syntax), error-frame decoding,
 * candump log lines, and prs_can_open's dispatch on the bus spec.
 *
 * The text parsers are strict and bounded: they are fed files and fuzzed, so
 * every malformed line is an error naming the column, never a guess. */
#include "prs_can.h"

#include <ctype.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <errno.h>
#include <string.h>

int prs_can_fail(prs_can_err *e, prs_can_code code, const char *fmt, ...) {
  if (e) {
    uint32_t keep = code == PRS_CAN_EABORT ? e->detail : 0;
    e->code = code;
    e->domain = PRS_DOM_CAN;
    e->detail = keep;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(e->msg, sizeof e->msg, fmt, ap);
    va_end(ap);
  }
  return code;
}

int prs_can_format(const prs_can_frame *f, char *buf, size_t cap) {
  static const char hex[] = "0123456789ABCDEF";
  char tmp[40];
  int n;
  if (f->len > 8) return -1;
  if (f->id & PRS_CAN_EFF) n = snprintf(tmp, sizeof tmp, "%08X#", (unsigned)(f->id & PRS_CAN_EFF_MASK));
  else if (f->id & PRS_CAN_ERR) n = snprintf(tmp, sizeof tmp, "%08X#", (unsigned)(f->id & (PRS_CAN_EFF_MASK | PRS_CAN_ERR)));
  else n = snprintf(tmp, sizeof tmp, "%03X#", (unsigned)(f->id & PRS_CAN_SFF_MASK));
  if (f->id & PRS_CAN_RTR) {
    tmp[n++] = 'R';
    if (f->len) tmp[n++] = (char)('0' + f->len);
  } else
    for (int i = 0; i < f->len; i++) {
      tmp[n++] = hex[f->data[i] >> 4];
      tmp[n++] = hex[f->data[i] & 15];
    }
  tmp[n] = 0;
  if ((size_t)n >= cap) return -1;
  memcpy(buf, tmp, (size_t)n + 1);
  return n;
}

static int hexval(int c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

int prs_can_parse(const char *s, prs_can_frame *f, prs_can_err *e) {
  memset(f, 0, sizeof *f);
  const char *hash = strchr(s, '#');
  if (!hash) return prs_can_fail(e, PRS_CAN_EINVAL, "CAN frame '%.40s': no '#' between identifier and data", s);
  if (hash[1] == '#')
    return prs_can_fail(e, PRS_CAN_EINVAL, "CAN frame '%.40s': CAN FD frames ('##') are not supported (classic CAN, 0..8 bytes, only)", s);
  size_t idlen = (size_t)(hash - s);
  if (idlen != 3 && idlen != 8)
    return prs_can_fail(e, PRS_CAN_EINVAL, "CAN frame '%.40s': identifier must have 3 (standard) or 8 (extended) hex digits, has %zu",
                        s, idlen);
  uint32_t id = 0;
  for (size_t i = 0; i < idlen; i++) {
    int v = hexval((unsigned char)s[i]);
    if (v < 0) return prs_can_fail(e, PRS_CAN_EINVAL, "CAN frame '%.40s': '%c' at column %zu is not a hex digit", s, s[i], i + 1);
    id = id << 4 | (uint32_t)v;
  }
  if (idlen == 3) {
    if (id > PRS_CAN_SFF_MASK) return prs_can_fail(e, PRS_CAN_EINVAL, "CAN frame '%.40s': standard identifier %03X > 7FF", s, (unsigned)id);
  } else {
    if (id & PRS_CAN_ERR) id = (id & (PRS_CAN_EFF_MASK | PRS_CAN_ERR));
    else if (id > PRS_CAN_EFF_MASK)
      return prs_can_fail(e, PRS_CAN_EINVAL, "CAN frame '%.40s': extended identifier %08X > 1FFFFFFF", s, (unsigned)id);
    else id |= PRS_CAN_EFF;
  }
  f->id = id;
  const char *d = hash + 1;
  if (*d == 'R' || *d == 'r') {
    f->id |= PRS_CAN_RTR;
    d++;
    if (*d >= '0' && *d <= '8') f->len = (uint8_t)(*d++ - '0');
    if (*d && !isspace((unsigned char)*d))
      return prs_can_fail(e, PRS_CAN_EINVAL, "CAN frame '%.40s': junk after remote request 'R'", s);
    return 0;
  }
  int n = 0;
  while (*d && !isspace((unsigned char)*d)) {
    if (*d == '.') { d++; continue; } /* cansend allows 11#22.33 */
    int hi = hexval((unsigned char)d[0]), lo = hi < 0 ? -1 : hexval((unsigned char)d[1]);
    if (hi < 0 || lo < 0)
      return prs_can_fail(e, PRS_CAN_EINVAL, "CAN frame '%.40s': bad data byte at column %d (need pairs of hex digits)", s,
                          (int)(d - s) + 1);
    if (n == 8) return prs_can_fail(e, PRS_CAN_EINVAL, "CAN frame '%.40s': more than 8 data bytes", s);
    f->data[n++] = (uint8_t)(hi << 4 | lo);
    d += 2;
  }
  f->len = (uint8_t)n;
  return 0;
}

int prs_can_errframe_text(const prs_can_frame *f, char *buf, size_t cap) {
  uint32_t c = f->id & PRS_CAN_EFF_MASK;
  size_t n = 0;
  buf[0] = 0;
#define ADD(...) do { if (n < cap) { int k_ = snprintf(buf + n, cap - n, __VA_ARGS__); if (k_ > 0) n += (size_t)k_; } } while (0)
#define SEP() do { if (n) ADD(", "); } while (0)
  if (c & PRS_CAN_ERR_BUSOFF) { SEP(); ADD("bus-off"); }
  if (c & PRS_CAN_ERR_ACK) { SEP(); ADD("no ACK (no other node on the bus, or bitrate mismatch)"); }
  if (c & PRS_CAN_ERR_TX_TIMEOUT) { SEP(); ADD("TX timeout"); }
  if (c & PRS_CAN_ERR_LOSTARB) { SEP(); ADD("lost arbitration at bit %u", f->len > 0 ? f->data[0] : 0); }
  if (c & PRS_CAN_ERR_CRTL) {
    SEP();
    ADD("controller problem:");
    uint8_t d = f->len > 1 ? f->data[1] : 0;
    static const char *const nm[] = {"RX overflow", "TX overflow", "RX error warning", "TX error warning",
                                     "RX error passive", "TX error passive", "back to error active"};
    int any = 0;
    for (int i = 0; i < 7; i++)
      if (d & (1 << i)) { ADD("%s %s", any ? "," : "", nm[i]); any = 1; }
    if (!any) ADD(" unspecified");
  }
  if (c & PRS_CAN_ERR_PROT) { SEP(); ADD("protocol violation (type 0x%02X, location 0x%02X)", f->len > 2 ? f->data[2] : 0, f->len > 3 ? f->data[3] : 0); }
  if (c & PRS_CAN_ERR_TRX) { SEP(); ADD("transceiver status 0x%02X", f->len > 4 ? f->data[4] : 0); }
  if (c & PRS_CAN_ERR_BUSERROR) { SEP(); ADD("bus error"); }
  if (c & PRS_CAN_ERR_RESTARTED) { SEP(); ADD("controller restarted"); }
  if (!n) ADD("error frame class 0x%03X", (unsigned)c);
#undef ADD
#undef SEP
  return (int)n;
}

void prs_can_trace(prs_can_transport *t, const prs_can_frame *f) {
  if (t->trace) {
    const char *ifn = strchr(t->name, ':');
    prs_candump_write(t->trace, f->t + t->epoch, ifn ? ifn + 1 : t->name, f, NULL);
  }
}

int prs_candump_write(FILE *out, double t, const char *ifname, const prs_can_frame *fr, prs_can_err *e) {
  char txt[40];
  if (prs_can_format(fr, txt, sizeof txt) < 0)
    return -prs_can_fail(e, PRS_CAN_EINVAL, "frame %03X: %u data bytes (at most 8)", (unsigned)(fr->id & PRS_CAN_EFF_MASK), fr->len);
  /* refuse what prs_candump_parse could not read back */
  if (!(t >= 0 && t < 1e12)) return -prs_can_fail(e, PRS_CAN_EINVAL, "frame %03X: time %g is not in [0, 1e12) s", (unsigned)(fr->id & PRS_CAN_EFF_MASK), t);
  size_t il = strlen(ifname);
  int ifok = il >= 1 && il <= 15;
  for (size_t i = 0; ifok && i < il; i++) ifok = (unsigned char)ifname[i] > ' ' && (unsigned char)ifname[i] < 0x7F;
  if (!ifok) return -prs_can_fail(e, PRS_CAN_EINVAL, "interface name '%.40s': 1 to 15 characters without blanks", ifname);
  long sec = (long)floor(t);
  long usec = (long)llround((t - (double)sec) * 1e6);
  if (usec >= 1000000) { sec++; usec -= 1000000; }
  if (fprintf(out, "(%010ld.%06ld) %s %s\n", sec, usec, ifname, txt) < 0) {
    int err = errno;
    prs_can_fail(e, PRS_CAN_EIO, "%s", strerror(err));
    if (e) e->detail = (uint32_t)err;
    return -1;
  }
  return 0;
}

/* candump parse errors fill e and return -1 (1 means "a frame") */
#define bad(e, ...) (prs_can_fail(e, PRS_CAN_EINVAL, __VA_ARGS__), -1)

int prs_candump_parse(const char *line, double *t, char *ifname, size_t ifcap, prs_can_frame *fr, prs_can_err *e) {
  const char *p = line;
  if (*p != '(') return 0;
  p++;
  long long sec = 0, usec = 0;
  int nd = 0;
  while (isdigit((unsigned char)*p)) {
    if (++nd > 12) return bad(e, "candump line: timestamp seconds too long at column %d", (int)(p - line) + 1);
    sec = sec * 10 + (*p++ - '0');
  }
  if (!nd || *p != '.') return bad(e, "candump line: expected '(seconds.micro)' at column %d", (int)(p - line) + 1);
  p++;
  nd = 0;
  long long scale = 1;
  while (isdigit((unsigned char)*p)) {
    if (++nd > 9) return bad(e, "candump line: timestamp fraction too long at column %d", (int)(p - line) + 1);
    usec = usec * 10 + (*p++ - '0');
    scale *= 10;
  }
  if (!nd || *p != ')') return bad(e, "candump line: expected ')' after the timestamp at column %d", (int)(p - line) + 1);
  p++;
  *t = (double)sec + (double)usec / (double)scale;
  if (*p != ' ') return bad(e, "candump line: expected a space and the interface name at column %d", (int)(p - line) + 1);
  while (*p == ' ') p++;
  size_t k = 0;
  while (*p && *p != ' ' && *p != '\n' && *p != '\r') {
    if (k + 1 >= ifcap || k >= 15) return bad(e, "candump line: interface name too long at column %d", (int)(p - line) + 1);
    ifname[k++] = *p++;
  }
  if (ifcap) ifname[k] = 0;
  if (!k) return bad(e, "candump line: missing interface name");
  while (*p == ' ') p++;
  char frame[64];
  size_t n = 0;
  while (*p && !isspace((unsigned char)*p)) {
    if (p[0] == '#' && p[1] == '#') return bad(e, "candump line: CAN FD frames are not supported (column %d: '##')", (int)(p - line) + 1);
    if (n + 1 >= sizeof frame) return bad(e, "candump line: frame text too long at column %d", (int)(p - line) + 1);
    frame[n++] = *p++;
  }
  frame[n] = 0;
  if (!n) return bad(e, "candump line: missing frame after interface '%s'", ifname);
  /* trailing text (candump -x's direction marks) is ignored, as canplayer does */
  if (prs_can_parse(frame, fr, e)) return -1;
  fr->t = *t;
  return 1;
}

prs_can_transport *prs_can_open(const char *spec, prs_can_err *e) {
  if (!spec) { prs_can_fail(e, PRS_CAN_EINVAL, "no bus named (\"virtual\" or \"socketcan:<ifname>\")"); return NULL; }
  if (!strcmp(spec, "virtual")) {
    prs_vbus *b = prs_vbus_new();
    if (!b) { prs_can_fail(e, PRS_CAN_ENOMEM, "virtual: out of memory"); return NULL; }
    prs_can_transport *t = prs_vbus_endpoint(b, e);
    prs_vbus_free(b); /* the endpoint holds the bus; it is freed with its last endpoint */
    return t;
  }
  if (!strncmp(spec, "socketcan:", 10)) return prs_socketcan_open(spec + 10, e);
  prs_can_fail(e, PRS_CAN_EINVAL, "bus '%s': unknown transport (expected \"virtual\" or \"socketcan:<ifname>\", e.g. socketcan:can0)", spec);
  return NULL;
}

void prs_can_close(prs_can_transport *t) {
  if (t) t->ops->close(t);
}
