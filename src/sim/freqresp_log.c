/* freqresp_log.c — the frequency response of the closed loop as a prs_log,
 * the form prs.sim.freqresp returns and prs.plot.bode draws.
 *
 * Why a log and not a matrix: a Bode plot is columns against f, saved and
 * compared like any other run; the same CSV tools read it. The phase is
 * unwrapped along frequency here, once, so every reader sees the same
 * continuous curve. */
#include "prs_sim.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

prs_status prs_freqresp_log(const prs_model *m, const prs_actuator_params act[3], const prs_controller_params *c,
                            const double pose[3], double h, int nf, const double *f, prs_log **out, prs_error *err) {
  static const char *const dof[3] = {"pz", "psi", "theta"};
  *out = NULL;
  if (nf < 1 || !f) return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "need at least one frequency, got %d", nf);
  double *H = malloc((size_t)nf * 18 * sizeof(double));
  if (!H) return prs_error_set(err, PRS_DOM_SIM, PRS_ENOMEM, "out of memory for %d frequencies", nf);
  prs_status rc = prs_freqresp(m, act, c, pose, h, nf, f, H, H + 9 * nf, err);
  if (rc) {
    free(H);
    return rc;
  }
  prs_log *lg = prs_log_new();
  int ok = lg && prs_log_add_column(lg, "f", "Hz") >= 0;
  for (int j = 0; j < 3 && ok; j++) {
    char n1[32], n2[32];
    snprintf(n1, sizeof n1, "mag_%s", dof[j]);
    snprintf(n2, sizeof n2, "phase_%s", dof[j]);
    ok = prs_log_add_column(lg, n1, "dB") >= 0 && prs_log_add_column(lg, n2, "deg") >= 0;
  }
  ok = ok && !prs_log_reserve(lg, (size_t)nf);
  double prev[3] = {0, 0, 0};
  for (int k = 0; k < nf && ok; k++) {
    double row[7];
    row[0] = f[k];
    for (int j = 0; j < 3; j++) {
      double re = H[9 * k + 4 * j], im = H[9 * nf + 9 * k + 4 * j];
      double ph = atan2(im, re) * 180 / M_PI;
      if (k) ph += 360.0 * round((prev[j] - ph) / 360.0);
      prev[j] = ph;
      row[1 + 2 * j] = 20 * log10(hypot(re, im));
      row[2 + 2 * j] = ph;
    }
    ok = !prs_log_append(lg, row);
  }
  free(H);
  char buf[64];
  snprintf(buf, sizeof buf, "%.9g %.9g %.9g", pose[0], pose[1], pose[2]);
  ok = ok && !prs_log_set_meta(lg, "source", "prs.sim.freqresp (linearised sampled-data loop, coupled)") &&
       !prs_log_set_meta(lg, "pose", buf);
  if (!ok) {
    prs_log_free(lg);
    return prs_error_set(err, PRS_DOM_SIM, PRS_ENOMEM, "out of memory building the log");
  }
  *out = lg;
  return PRS_OK;
}
