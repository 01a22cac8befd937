/* busload.c — see prs_busload.h. */
#include "prs_busload.h"

#include <math.h>
#include <stdio.h>

int prs_busload_bits(const prs_busload_cfg *c) {
  int bits = prs_can_frame_bits(c->sync_bytes);
  for (int i = 0; i < c->nframes; i++) bits += prs_can_frame_bits(c->bytes[i]);
  return bits;
}

double prs_busload(const prs_busload_cfg *c) {
  double per_s = prs_busload_bits(c) / c->period;
  if (c->hb_period > 0) per_s += c->hb_nodes * prs_can_frame_bits(1) / c->hb_period;
  return per_s / c->bitrate;
}

int prs_busload_check(const prs_busload_cfg *c, double limit, char *msg, size_t cap) {
  if (!(c->bitrate > 0) || !(c->period > 0)) {
    snprintf(msg, cap, "bus load: bitrate %g bit/s and period %g s must be positive", c->bitrate, c->period);
    return -1;
  }
  double load = prs_busload(c);
  if (load <= limit) return 0;
  int bits = prs_busload_bits(c);
  double hb = c->hb_period > 0 ? c->hb_nodes * prs_can_frame_bits(1) / c->hb_period : 0;
  double room = limit * c->bitrate - hb; /* bit/s left for the cyclic frames */
  if (room <= 0) {
    snprintf(msg, cap, "bus load %.0f%% > %.0f%%: heartbeats alone take %.0f%% of %.0f kbit/s", 100 * load,
             100 * limit, 100 * hb / c->bitrate, c->bitrate / 1e3);
    return -1;
  }
  double pmin = bits / room;
  snprintf(msg, cap,
           "bus load %.0f%% exceeds %.0f%% at %.0f kbit/s: %d bits per %.3g ms cycle (SYNC + %d PDOs, worst-case "
           "stuffing); a period of at least %.4g ms (%.0f Hz) fits, or fewer/shorter PDOs",
           100 * load, 100 * limit, c->bitrate / 1e3, bits, c->period * 1e3, c->nframes, ceil(pmin * 1e6) / 1e3,
           floor(1 / pmin));
  return -1;
}
