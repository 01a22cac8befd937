/* prs_histo.h — a fixed histogram for the real-time loop's self-measurement
 * (period jitter, compute time): recording is one division and an
 * increment, so it can run every cycle without allocating; percentiles are
 * read from the bins afterwards, exact to a bin width. Values in seconds,
 * bins of PRS_HISTO_BIN (1 us) up to PRS_HISTO_BINS us, overflow counted in
 * the last bin; the exact maximum and minimum are kept on the side. */
#ifndef PRS_HISTO_H
#define PRS_HISTO_H

#include <math.h>
#include <stdint.h>
#include <string.h>

#define PRS_HISTO_BINS 20000
#define PRS_HISTO_BIN 1e-6

typedef struct {
  uint32_t bin[PRS_HISTO_BINS];
  uint64_t n;
  double max, min, sum;
} prs_histo;

static inline void prs_histo_reset(prs_histo *h) {
  memset(h, 0, sizeof *h);
  h->min = INFINITY;
  h->max = -INFINITY;
}

static inline void prs_histo_add(prs_histo *h, double v) {
  double a = fabs(v);
  long k = (long)(a / PRS_HISTO_BIN);
  if (k >= PRS_HISTO_BINS || k < 0) k = PRS_HISTO_BINS - 1;
  h->bin[k]++;
  h->n++;
  h->sum += a;
  if (v > h->max) h->max = v;
  if (v < h->min) h->min = v;
}

/* |v| percentile q in [0, 1], upper edge of the bin (seconds); NAN if empty */
static inline double prs_histo_quantile(const prs_histo *h, double q) {
  if (!h->n) return NAN;
  uint64_t want = (uint64_t)ceil(q * (double)h->n), acc = 0;
  if (want < 1) want = 1;
  for (long k = 0; k < PRS_HISTO_BINS; k++) {
    acc += h->bin[k];
    if (acc >= want) return (k + 1) * PRS_HISTO_BIN;
  }
  return PRS_HISTO_BINS * PRS_HISTO_BIN;
}

#endif
