/* prs_busload.h — the CAN bus load of a cyclic configuration, with the
 * worst-case bit stuffing of classic CAN with 11-bit identifiers:
 *   bits(n) = 47 + 8n + floor((34 + 8n - 1) / 4)   (n data bytes)
 * (55 bits for n = 0, 135 for n = 8; see CANOPEN.md). The rig refuses a
 * period and PDO set above the limit (70%) with a message that says what
 * would fit. Pure arithmetic, no state. */
#ifndef PRS_BUSLOAD_H
#define PRS_BUSLOAD_H

#include <stddef.h>

#define PRS_BUSLOAD_MAX_FRAMES 64

typedef struct {
  double bitrate;       /* bit/s, e.g. 1e6 */
  double period;        /* s, the SYNC period */
  int sync_bytes;       /* 0, or 1 with a SYNC counter */
  int nframes;          /* cyclic frames per period besides SYNC (PDOs) */
  int bytes[PRS_BUSLOAD_MAX_FRAMES];
  double hb_period;     /* heartbeat producer period (s), 0 = none */
  int hb_nodes;         /* nodes producing heartbeats */
} prs_busload_cfg;

static inline int prs_can_frame_bits(int n) { return 47 + 8 * n + (34 + 8 * n - 1) / 4; }

/* bits per period (SYNC + PDOs), and the load fraction including heartbeats */
int prs_busload_bits(const prs_busload_cfg *c);
double prs_busload(const prs_busload_cfg *c);
/* 0 when load <= limit; otherwise -1 and msg says the load, the breakdown
 * and the shortest period (and the fastest rate) that would fit. */
int prs_busload_check(const prs_busload_cfg *c, double limit, char *msg, size_t cap);

#endif
