/* rig_virtual.c — where the rig's transport comes from; the only file of
 * the rig that knows the virtual bus and the drive simulator.
 *
 * A real bus ("socketcan:can0") is just prs_can_open, paced by the wall
 * clock. "virtual" is the whole simulated machine wired here: a private
 * virtual bus, one endpoint for the rig's master and one for the drive
 * simulator (three CiA 402 drives sharing one plant, the rig's model),
 * registered as the bus's agent so that waiting on the rig's endpoint runs
 * the drives (lockstep: simulated time moves only when the rig waits, and
 * a whole experiment runs faster than real time and deterministically;
 * cfg.realtime paces it by the wall clock instead). The rig gets the
 * transport, the pacing and, for fault injection, the simulator handle;
 * everything else it does is the same on both buses.
 *
 * Power-on. The simulated drives count their encoders from the plant's
 * absolute slider position 0 until they are homed. The rig's convention
 * (prs_rig.h) is that drive position 0 is the model's home pose, where the
 * simulated machine powers on; so the wiring homes the simulated drives
 * there (method 37, on the current position) before the rig sees them, as
 * if their encoders were absolute and zeroed at home. A real machine is
 * homed by rig:home.
 *
 * Encoder counts. The simulated drives are the machine: they count their
 * encoders with the drive simulator's own resolution (c->sim.counts_per_rev,
 * prs.rig.open{sim = {counts_per_rev = }}, default 4096 increments per
 * motor turn, one value for the three drives as prs_dsim_config holds it),
 * as a real drive counts with the encoder it has. The rig's units
 * (c->units[i].counts_per_rev) are the host's conversion of those counts,
 * which a calibration's encoder scales change per axis
 * (prs.calib.rig_options: counts_per_rev_i / scale_i). So here, as on a
 * real bus, a conversion that differs from the drives' resolution reads
 * the sliders scaled by the ratio; the drives never follow the rig's
 * belief (they once counted with axis 1's conversion, which made an
 * applied scale1 rescale every axis's counts).
 *
 * The host's heartbeat. On a real bus a thread of its own produces it
 * (rig_heartbeat.c). The virtual bus is single-threaded (its clock moves
 * only inside a wait), so no thread may send on it; instead the heartbeat
 * is one more agent of the bus with an endpoint of its own, sending
 * 0x700 + host = 0x05 whenever the bus's own time passes a multiple of the
 * period. It is produced during homing, SDO work and pauses of the loop
 * alike, because all of them wait on the bus; and as on a real bus nothing
 * in the rig can forget it: only closing the rig removes it. When nobody
 * waits (a frozen prsh in lockstep) bus time stands still, and so do the
 * simulated drives that would notice. */
#include "rig_internal.h"

#include <stdlib.h>
#include <string.h>

typedef struct {
  prs_vbus *vbus;
  prs_can_transport *t, *t_sim, *t_hb;
  prs_dsim *sim;
  int hb_node;
  double hb_period, hb_due; /* bus time of the next heartbeat */
} virt;

static void hb_step(void *ctx, double now) {
  virt *v = ctx;
  prs_can_frame junk;
  while (prs_can_recv(v->t_hb, &junk, NULL) > 0) {
  }
  if (now + 1e-9 < v->hb_due) return;
  prs_can_frame f = {.id = PRS_CO_HEARTBEAT + (uint32_t)v->hb_node, .len = 1, .data = {PRS_NMT_S_OPERATIONAL}};
  prs_can_send(v->t_hb, &f, NULL);
  while (v->hb_due <= now + 1e-9) v->hb_due += v->hb_period; /* one frame per due time, none to catch up */
}

static double hb_next(void *ctx, double now) {
  (void)now;
  return ((virt *)ctx)->hb_due;
}

static prs_status virt_hb_start(void *priv, int node, double period, prs_error *err) {
  virt *v = priv;
  prs_can_err ce;
  if (v->t_hb) return PRS_OK;
  if (!(v->t_hb = prs_vbus_endpoint(v->vbus, &ce))) {
    if (err) *err = ce;
    return prs_error_wrap(err, "host heartbeat: ");
  }
  uint32_t none = PRS_CO_HEARTBEAT + (uint32_t)node; /* it does not receive its own frames: receive nothing */
  prs_can_ops const *ops = v->t_hb->ops;
  if (ops->set_filter) ops->set_filter(v->t_hb, &none, 1, NULL);
  v->hb_node = node;
  v->hb_period = period;
  v->hb_due = prs_vbus_now(v->vbus);
  prs_vbus_agent a = {hb_step, hb_next, v};
  if (prs_vbus_add_agent(v->vbus, &a, &ce)) {
    if (err) *err = ce;
    return prs_error_wrap(err, "host heartbeat: ");
  }
  return PRS_OK;
}

static void virt_close(void *priv) {
  virt *v = priv;
  if (!v) return;
  if (v->t_hb) {
    prs_vbus_remove_agent(v->vbus, v);
    prs_can_close(v->t_hb);
  }
  if (v->sim) prs_dsim_free(v->sim);
  if (v->t_sim) prs_can_close(v->t_sim);
  if (v->t) prs_can_close(v->t);
  if (v->vbus) prs_vbus_free(v->vbus);
  free(v);
}

static void real_close(void *priv) {
  if (priv) prs_can_close(priv);
}

static prs_status virt_power_on(void *priv, prs_co_master *co, const prs_rig_cfg *c, prs_error *err) {
  (void)priv;
  prs_402_homing h;
  prs_402_homing_default(&h); /* method 37 */
  for (int ax = 0; ax < 3; ax++) {
    prs_402_drive d;
    prs_402_drive_init(&d, co, (uint8_t)c->nodes[ax]);
    prs_can_err ce;
    if (prs_402_home(&d, &h, &ce) || prs_402_to(&d, PRS_402_SWITCH_ON_DISABLED, &ce)) {
      if (err) *err = ce;
      return prs_error_wrap(err, "simulated drive of axis %d: zeroing at home: ", ax + 1);
    }
  }
  return PRS_OK;
}

prs_status rig_bus_open(rig_bus *b, const prs_rig_cfg *c, const prs_model *m, prs_error *err) {
  memset(b, 0, sizeof *b);
  prs_can_err ce;
  if (strcmp(c->bus, "virtual")) {
    if (!(b->t = prs_can_open(c->bus, &ce))) {
      if (err) *err = ce;
      return ce.code ? ce.code : PRS_EIO;
    }
    b->pace = RIG_PACE_WALL;
    b->source = "rig";
    b->close = real_close;
    b->priv = b->t;
    return PRS_OK;
  }
  virt *v = calloc(1, sizeof *v);
  if (!v || !(v->vbus = prs_vbus_new())) {
    free(v);
    return prs_fail(err, PRS_ENOMEM, "out of memory for the virtual bus");
  }
  if (!(v->t = prs_vbus_endpoint(v->vbus, &ce)) || !(v->t_sim = prs_vbus_endpoint(v->vbus, &ce))) goto fail;
  prs_dsim_config sc = c->sim;
  for (int i = 0; i < 3; i++) sc.nodes[i] = c->nodes[i];
  sc.model = m;
  if (c->has_plant) sc.plant_desc = &c->plant; /* copied by the simulator */
  /* a conversion far from what the drives count is a configuration
   * mistake, not an encoder scale (a calibration's are per mille): refused
   * before anything is built, not read as a machine twice as large */
  for (int i = 0; i < 3; i++) {
    double k = c->units[i].counts_per_rev / sc.counts_per_rev;
    if (!(k > 0.9 && k < 1.1)) {
      virt_close(v);
      return prs_fail(err, PRS_EINVAL,
                      "axis %d: the rig converts with counts_per_rev = %g but the simulated drives count %g "
                      "increments per motor turn (a factor %.4g; only a calibration's encoder scale, within 10 %%, "
                      "may part them): for a machine of that resolution set sim = {counts_per_rev = %g} as well",
                      i + 1, c->units[i].counts_per_rev, sc.counts_per_rev, k, c->units[i].counts_per_rev);
    }
  }
  if (!(v->sim = prs_dsim_new(&sc, v->t_sim, &ce)) || prs_dsim_attach_vbus(v->sim, &ce)) {
    prs_error_wrap(&ce, "drive simulator: ");
    goto fail;
  }
  b->t = v->t;
  b->sim = v->sim;
  b->pace = c->realtime ? RIG_PACE_WALL : RIG_PACE_LOCKSTEP;
  b->source = "rig (virtual bus, simulated drives)";
  b->power_on = virt_power_on;
  b->hb_start = virt_hb_start;
  b->close = virt_close;
  b->priv = v;
  return PRS_OK;
fail:
  virt_close(v);
  if (err) *err = ce;
  return ce.code ? ce.code : PRS_EIO;
}

void rig_bus_close(rig_bus *b) {
  if (b->close) b->close(b->priv);
  memset(b, 0, sizeof *b);
}
