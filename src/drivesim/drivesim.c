/* drivesim.c — simulated CiA 402 drives on a shared manipulator plant.
 *
 * Why it is built this way:
 *  - Protocol and physics are separate halves of one node: the protocol
 *    half (NMT, heartbeat, SDO server over prs_od, PDOs, the CiA 402 state
 *    machine) reacts to frames; the physics half runs the drive's loops and
 *    steps the shared prs_plant in fixed steps h. The plant is integrated
 *    lazily up to the time of each frame, so on the virtual bus nothing
 *    happens between events and a 10 s experiment costs only its physics.
 *  - The plant and the loops are the simulation layer's (prs_actuator.h,
 *    prs_controller.h), not a copy: the drives see the same mechanism as
 *    prs.sim, coupled through M(s).
 *  - Simplifications, said here so nobody mistakes them for the EPOS4:
 *    fault reaction is immediate (torque off, FAULT) instead of a ramp;
 *    quick stop commands zero velocity at once; CSP holds each target
 *    until the next SYNC (no interpolation); only the homing methods 35/37
 *    (current position) and -1..-4 (current threshold against a hard stop)
 *    exist; the hard stops act on the motor shaft, because the plant takes
 *    motor torques only; Coulomb friction acts on the motor shaft too.
 *  - Perturbations use a private xorshift generator seeded from the config,
 *    so a run is a pure function of its inputs. */
#include "prs_drivesim.h"

#include "prs_canopen.h"
#include "prs_cia402.h"
#include "prs_od.h"

#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#define NENT 200

typedef struct {
  uint32_t cob;
  uint8_t trans, nsub;
  uint16_t inhibit, event;
  uint8_t nmap;
  uint32_t map[8];
  uint8_t count;
  int has_pending;
  prs_can_frame pending;
  double next_t;
} pdo_t;

typedef struct dnode {
  struct prs_dsim *sim;
  int axis;
  uint8_t id;
  uint8_t nmt;
  int booted;
  prs_od od;
  prs_od_entry ent[NENT];
  prs_sdo_server sdo;
  /* CiA 301 objects */
  uint32_t device_type;
  uint8_t err_reg, err_n;
  uint32_t err_field[8];
  char name[32], hw[16], swv[24];
  uint16_t hb_ms;
  uint32_t sync_cob, emcy_cob, cycle_us;
  uint8_t id_n;
  uint32_t vendor, product, revision, serial;
  pdo_t rpdo[4], tpdo[4];
  /* CiA 402 objects */
  uint16_t cw, cw_prev, sw;
  int8_t mode, mode_disp;
  int32_t pos_act, vel_act, target_pos, target_vel, fe_act, pos_demand;
  int16_t target_torque, torque_act, current_act;
  int32_t current_avg_ma;
  uint16_t max_torque;
  uint32_t rated_torque, rated_current;
  uint32_t fe_window;
  uint16_t fe_timeout;
  uint8_t lim_n, hs_n, ip_n, avg_n;
  int32_t sw_lim[2];
  int8_t hm_method;
  uint32_t hm_speed[2], hm_acc, cur_threshold, prof_vel, prof_acc;
  int32_t home_offset;
  int16_t qs_option;
  uint8_t ip_period;
  int8_t ip_exp;
  uint16_t err_code;
  /* internal */
  prs_402_state state;
  double mode_t; /* when the pending mode shows in 0x6061 */
  int mode_pending;
  double zero_th1; /* motor angle at position 0 */
  double th_demand;
  prs_ctl_state ctl;
  double fe_since;
  int fe_flag;
  int hm_phase; /* 0 idle, 1 search, 2 move off, 3 done, 4 error */
  double hm_t0, hm_goal;
  double pp_goal;
  double thq_prev;
  int inj_nohb, inj_nosdo, inj_silent, stuck;
  double next_hb;
  uint8_t hbc_n;
  uint32_t hbc[2];       /* 0x1016: consumer entries (node << 16 | ms) */
  double hbc_last[2];    /* when that node's heartbeat was last seen; < 0 never (not yet monitored) */
} dnode;

struct prs_dsim {
  prs_dsim_config c;
  prs_model model;
  prs_plant plant[8]; /* [direction bits] when kt_neg != 1, else only [0] */
  int nplants;
  prs_plant_ws ws;
  prs_can_transport *t;
  prs_vbus *vbus;
  dnode node[3];
  int has[3];
  double hold_th[3];
  prs_ctl_state hold_ctl[3];
  double tau[3];      /* commanded motor torque */
  double t0, tphys;   /* plant time = t0 + k h */
  long k, nvel;
  int started, dead;
  char err[240];
  uint64_t rng;
  double noise_spare;
  int have_spare;
  struct {
    double t;
    int node, fault;
    uint16_t code;
  } sched[PRS_DSIM_MAX_SCHEDULED]; /* sorted by t, stable */
  int nsched;
};

/* ---- helpers ----------------------------------------------------------- */
static double urand(prs_dsim *s) {
  uint64_t x = s->rng;
  x ^= x >> 12;
  x ^= x << 25;
  x ^= x >> 27;
  s->rng = x;
  return ((x * 2685821657736338717ull) >> 11) * (1.0 / 9007199254740992.0);
}

static double nrand(prs_dsim *s) {
  if (s->have_spare) {
    s->have_spare = 0;
    return s->noise_spare;
  }
  double u1 = urand(s), u2 = urand(s);
  if (u1 < 1e-300) u1 = 1e-300;
  double r = sqrt(-2 * log(u1));
  s->noise_spare = r * sin(2 * M_PI * u2);
  s->have_spare = 1;
  return r * cos(2 * M_PI * u2);
}

static void dsend(dnode *n, const prs_can_frame *f) {
  if (n->inj_silent) return;
  prs_can_send(n->sim->t, f, NULL);
}

static double cnt2rad(const dnode *n) { return 2 * M_PI / n->sim->c.counts_per_rev; }

static int32_t clamp_i32(double x) { return x > 2147483647.0 ? 2147483647 : x < -2147483648.0 ? (-2147483647 - 1) : (int32_t)lround(x); }
static int16_t clamp_i16(double x) { return x > 32767 ? 32767 : x < -32768 ? -32768 : (int16_t)lround(x); }

static void emcy(dnode *n, uint16_t code) {
  prs_can_frame f = {0};
  f.id = 0x80u + n->id;
  f.len = 8;
  f.data[0] = (uint8_t)code;
  f.data[1] = (uint8_t)(code >> 8);
  f.data[2] = n->err_reg;
  dsend(n, &f);
}

static uint8_t reg_bits(uint16_t code) {
  uint8_t r = 0x01;
  switch (code >> 12) {
  case 2: r |= 0x02; break;
  case 3: r |= 0x04; break;
  case 4: r |= 0x08; break;
  case 8: r |= (code >> 8) == 0x86 ? 0x20 : 0x10; break;
  default: r |= 0x80; break;
  }
  return r;
}

static void enter_fault(dnode *n, uint16_t code) {
  n->err_code = code;
  n->err_reg |= reg_bits(code);
  memmove(&n->err_field[1], &n->err_field[0], 7 * sizeof n->err_field[0]);
  n->err_field[0] = code;
  if (n->err_n < 8) n->err_n++;
  n->state = PRS_402_FAULT;
  n->hm_phase = n->hm_phase == 1 || n->hm_phase == 2 ? 4 : n->hm_phase;
  emcy(n, code);
}

/* ---- object dictionary ------------------------------------------------- */
static void node_defaults(dnode *n, int comm_only) {
  prs_dsim *s = n->sim;
  n->device_type = 0x00020192u; /* CiA 402, servo drive */
  snprintf(n->name, sizeof n->name, "prsh drivesim axis %d", n->axis + 1);
  snprintf(n->hw, sizeof n->hw, "sim");
  snprintf(n->swv, sizeof n->swv, "prsh %s", prs_version());
  n->hb_ms = s->c.heartbeat_ms;
  n->sync_cob = 0x80;
  n->emcy_cob = 0x80u + n->id;
  n->cycle_us = 0;
  n->id_n = 4;
  n->hbc_n = 2;
  n->hbc[0] = n->hbc[1] = 0;
  n->hbc_last[0] = n->hbc_last[1] = -1;
  n->vendor = 0x000000FBu; /* maxon's CiA vendor id is 0xFB; the product code below says it is simulated */
  n->product = 0x5053494Du; /* "MISP" */
  n->revision = 0x00010000u;
  n->serial = 1000u + n->id;
  static const uint32_t rmap[4][2] = {{0x60400010u, 0}, {0x60400010u, 0x607A0020u}, {0x60400010u, 0x60FF0020u}, {0x60400010u, 0x60710010u}};
  static const uint32_t tmap[4][2] = {{0x60410010u, 0}, {0x60410010u, 0x60640020u}, {0x60410010u, 0x606C0020u}, {0x60410010u, 0x60770010u}};
  for (int k = 0; k < 4; k++) {
    pdo_t *r = &n->rpdo[k], *t = &n->tpdo[k];
    memset(r, 0, sizeof *r);
    memset(t, 0, sizeof *t);
    r->nsub = 2;
    t->nsub = 5;
    r->cob = (0x200u + 0x100u * (uint32_t)k + n->id) | (k ? 0x80000000u : 0);
    t->cob = (0x180u + 0x100u * (uint32_t)k + n->id) | (k ? 0x80000000u : 0);
    r->trans = t->trans = 1;
    r->map[0] = rmap[k][0];
    r->map[1] = rmap[k][1];
    t->map[0] = tmap[k][0];
    t->map[1] = tmap[k][1];
    r->nmap = rmap[k][1] ? 2 : 1;
    t->nmap = tmap[k][1] ? 2 : 1;
  }
  if (comm_only) return;
  n->err_reg = 0;
  n->err_n = 0;
  memset(n->err_field, 0, sizeof n->err_field);
  n->cw = n->cw_prev = 0;
  n->mode = n->mode_disp = 0;
  n->mode_pending = 0;
  n->target_pos = n->target_vel = 0;
  n->target_torque = 0;
  n->max_torque = 3000;
  n->rated_torque = s->c.rated_torque;
  n->rated_current = s->c.rated_current;
  n->fe_window = 2000;
  n->fe_timeout = 0;
  n->lim_n = 2;
  n->sw_lim[0] = -2147483647 - 1;
  n->sw_lim[1] = 2147483647;
  n->hs_n = 2;
  n->hm_method = 37;
  n->hm_speed[0] = 2000;
  n->hm_speed[1] = 1000;
  n->hm_acc = 100000;
  n->cur_threshold = 1500;
  n->home_offset = 0;
  n->prof_vel = 4000;
  n->prof_acc = 100000;
  n->qs_option = 2;
  n->ip_n = 2;
  n->ip_period = 5;
  n->ip_exp = -3;
  n->err_code = 0;
  n->avg_n = 1;
  n->state = PRS_402_SWITCH_ON_DISABLED;
  n->zero_th1 = 0;
  n->hm_phase = 0;
  n->fe_flag = 0;
}

static int pdo_of(dnode *n, uint16_t index, pdo_t **p, int *tx) {
  int k = index & 0x1FF;
  if (index >= 0x1400 && index <= 0x1403) { *p = &n->rpdo[k]; *tx = 0; return 1; }
  if (index >= 0x1600 && index <= 0x1603) { *p = &n->rpdo[k]; *tx = 0; return 2; }
  if (index >= 0x1800 && index <= 0x1803) { *p = &n->tpdo[k]; *tx = 1; return 1; }
  if (index >= 0x1A00 && index <= 0x1A03) { *p = &n->tpdo[k]; *tx = 1; return 2; }
  return 0;
}

static uint32_t u32of(const uint8_t *d, size_t len) {
  uint32_t v = 0;
  for (size_t i = len; i-- > 0;) v = v << 8 | d[i];
  return v;
}

static void cw_changed(dnode *n);

static uint32_t hook(void *ctx, const prs_od_entry *en, const uint8_t *d, size_t len, int stored) {
  dnode *n = ctx;
  uint32_t v = u32of(d, len);
  pdo_t *p;
  int tx;
  int kind = pdo_of(n, en->index, &p, &tx);
  if (!stored) {
    if (kind == 1 && en->sub == 1) {
      if (v & 0x20000000u) return 0x06090030u; /* 29-bit identifiers not supported */
      if (!(p->cob & 0x80000000u) && !(v & 0x80000000u) && (v & 0x7FF) != (p->cob & 0x7FF)) return 0x06090030u;
      if (!(v & 0x80000000u) && ((v & 0x7FF) < 0x181 || (v & 0x7FF) > 0x57F)) return 0x06090030u;
      return 0;
    }
    if (kind == 1 && en->sub == 2) return (v > 240 && v < 254) ? 0x06090030u : 0;
    if (kind == 2) {
      if (!(p->cob & 0x80000000u)) return 0x06010000u; /* PDO valid: invalidate it first (remap sequence) */
      if (en->sub == 0) {
        if (v > 8) return 0x06090031u;
        int bits = 0;
        for (uint32_t i = 0; i < v; i++) {
          if (!p->map[i]) return 0x06040041u;
          bits += (int)(p->map[i] & 0xFF);
        }
        return bits > 64 ? 0x06040042u : 0;
      }
      if (p->nmap) return 0x06010000u; /* entries only while the count is 0 */
      if (v == 0) return 0;
      int ix;
      const prs_od_entry *m = prs_od_find(&n->od, (uint16_t)(v >> 16), (uint8_t)(v >> 8), &ix);
      if (!m) return ix ? 0x06090011u : 0x06020000u;
      if (!(m->access & PRS_OD_MAP) || (v & 0xFF) != (uint32_t)m->size * 8 || !(m->access & (tx ? PRS_OD_R : PRS_OD_W))) return 0x06040041u;
      return 0;
    }
    switch (en->index) {
    case 0x6060:
      switch ((int8_t)v) {
      case PRS_402_PP: case PRS_402_PV: case PRS_402_HM: case PRS_402_CSP: case PRS_402_CSV: case PRS_402_CST: return 0;
      default: return 0x06090030u;
      }
    case 0x6098:
      switch ((int8_t)v) {
      case 35: case 37: case -1: case -2: case -3: case -4: return 0;
      default: return 0x06090030u; /* switch-based methods need switches the simulator does not have */
      }
    case 0x605A:
      switch ((int16_t)v) {
      case 0: case 1: case 2: case 5: case 6: return 0;
      default: return 0x06090030u;
      }
    case 0x1003: return v ? 0x06090030u : 0;
    case 0x6076: case 0x6075: return v ? 0 : 0x06090032u;
    default: return 0;
    }
  }
  /* stored */
  if (en->index == 0x6040) cw_changed(n);
  else if (en->index == 0x6060) {
    n->mode_pending = 1;
    n->mode_t = n->sim->tphys + 1e-3; /* the drive confirms in 0x6061 a moment later */
  } else if (en->index == 0x1017) n->next_hb = n->sim->tphys + n->hb_ms * 1e-3;
  else if (en->index == 0x1016) n->hbc_last[en->sub - 1] = -1; /* monitoring starts with the first heartbeat */
  else if (en->index == 0x1003) memset(n->err_field, 0, sizeof n->err_field);
  else if (en->index == 0x607A && n->state == PRS_402_OPERATION_ENABLED && n->mode_disp == PRS_402_CSP)
    n->th_demand = n->zero_th1 + n->target_pos * cnt2rad(n);
  else if (kind == 1 && en->sub == 5) p->next_t = n->sim->tphys + p->event * 1e-3;
  return 0;
}

#define E(i, s, ty, ac, p) do { if (k >= NENT) return prs_can_fail(e, PRS_CAN_EINVAL, "drivesim: object dictionary overflow"); en[k].index = (i); en[k].sub = (s); en[k].type = (ty); en[k].access = (ac); en[k].ptr = (p); en[k].size = 0; k++; } while (0)
#define ES(i, s, cap, p) do { if (k >= NENT) return prs_can_fail(e, PRS_CAN_EINVAL, "drivesim: object dictionary overflow"); en[k].index = (i); en[k].sub = (s); en[k].type = PRS_OD_STR; en[k].access = PRS_OD_R; en[k].ptr = (p); en[k].size = (cap); k++; } while (0)

static int build_od(dnode *n, prs_can_err *e) {
  prs_od_entry *en = n->ent;
  int k = 0;
  const int R = PRS_OD_R, RW = PRS_OD_RW, RM = PRS_OD_R | PRS_OD_MAP, RWM = PRS_OD_RW | PRS_OD_MAP;
  E(0x1000, 0, PRS_OD_U32, R, &n->device_type);
  E(0x1001, 0, PRS_OD_U8, RM, &n->err_reg);
  E(0x1003, 0, PRS_OD_U8, RW, &n->err_n);
  for (int i = 0; i < 8; i++) E(0x1003, (uint8_t)(i + 1), PRS_OD_U32, R, &n->err_field[i]);
  E(0x1005, 0, PRS_OD_U32, R, &n->sync_cob);
  E(0x1006, 0, PRS_OD_U32, RW, &n->cycle_us);
  ES(0x1008, 0, sizeof n->name, n->name);
  ES(0x1009, 0, sizeof n->hw, n->hw);
  ES(0x100A, 0, sizeof n->swv, n->swv);
  E(0x1014, 0, PRS_OD_U32, R, &n->emcy_cob);
  E(0x1016, 0, PRS_OD_U8, R, &n->hbc_n);
  E(0x1016, 1, PRS_OD_U32, RW, &n->hbc[0]);
  E(0x1016, 2, PRS_OD_U32, RW, &n->hbc[1]);
  E(0x1017, 0, PRS_OD_U16, RW, &n->hb_ms);
  E(0x1018, 0, PRS_OD_U8, R, &n->id_n);
  E(0x1018, 1, PRS_OD_U32, R, &n->vendor);
  E(0x1018, 2, PRS_OD_U32, R, &n->product);
  E(0x1018, 3, PRS_OD_U32, R, &n->revision);
  E(0x1018, 4, PRS_OD_U32, R, &n->serial);
  for (int j = 0; j < 4; j++) {
    pdo_t *r = &n->rpdo[j], *t = &n->tpdo[j];
    E(0x1400 + j, 0, PRS_OD_U8, R, &r->nsub);
    E(0x1400 + j, 1, PRS_OD_U32, RW, &r->cob);
    E(0x1400 + j, 2, PRS_OD_U8, RW, &r->trans);
    E(0x1600 + j, 0, PRS_OD_U8, RW, &r->nmap);
    for (int i = 0; i < 8; i++) E(0x1600 + j, (uint8_t)(i + 1), PRS_OD_U32, RW, &r->map[i]);
    E(0x1800 + j, 0, PRS_OD_U8, R, &t->nsub);
    E(0x1800 + j, 1, PRS_OD_U32, RW, &t->cob);
    E(0x1800 + j, 2, PRS_OD_U8, RW, &t->trans);
    E(0x1800 + j, 3, PRS_OD_U16, RW, &t->inhibit);
    E(0x1800 + j, 5, PRS_OD_U16, RW, &t->event);
    E(0x1A00 + j, 0, PRS_OD_U8, RW, &t->nmap);
    for (int i = 0; i < 8; i++) E(0x1A00 + j, (uint8_t)(i + 1), PRS_OD_U32, RW, &t->map[i]);
  }
  E(0x30B2, 0, PRS_OD_U32, RW, &n->cur_threshold);
  E(0x30D1, 0, PRS_OD_U8, R, &n->avg_n);
  E(0x30D1, 1, PRS_OD_I32, RM, &n->current_avg_ma);
  E(0x30D2, 0, PRS_OD_U8, R, &n->avg_n);
  E(0x30D2, 1, PRS_OD_I16, RM, &n->torque_act);
  E(0x603F, 0, PRS_OD_U16, RM, &n->err_code);
  E(0x6040, 0, PRS_OD_U16, RWM, &n->cw);
  E(0x6041, 0, PRS_OD_U16, RM, &n->sw);
  E(0x605A, 0, PRS_OD_I16, RW, &n->qs_option);
  E(0x6060, 0, PRS_OD_I8, RWM, &n->mode);
  E(0x6061, 0, PRS_OD_I8, RM, &n->mode_disp);
  E(0x6062, 0, PRS_OD_I32, RM, &n->pos_demand);
  E(0x6064, 0, PRS_OD_I32, RM, &n->pos_act);
  E(0x6065, 0, PRS_OD_U32, RW, &n->fe_window);
  E(0x6066, 0, PRS_OD_U16, RW, &n->fe_timeout);
  E(0x606C, 0, PRS_OD_I32, RM, &n->vel_act);
  E(0x6071, 0, PRS_OD_I16, RWM, &n->target_torque);
  E(0x6072, 0, PRS_OD_U16, RW, &n->max_torque);
  E(0x6075, 0, PRS_OD_U32, RW, &n->rated_current);
  E(0x6076, 0, PRS_OD_U32, RW, &n->rated_torque);
  E(0x6077, 0, PRS_OD_I16, RM, &n->torque_act);
  E(0x6078, 0, PRS_OD_I16, RM, &n->current_act);
  E(0x607A, 0, PRS_OD_I32, RWM, &n->target_pos);
  E(0x607C, 0, PRS_OD_I32, RW, &n->home_offset);
  E(0x607D, 0, PRS_OD_U8, R, &n->lim_n);
  E(0x607D, 1, PRS_OD_I32, RW, &n->sw_lim[0]);
  E(0x607D, 2, PRS_OD_I32, RW, &n->sw_lim[1]);
  E(0x6081, 0, PRS_OD_U32, RW, &n->prof_vel);
  E(0x6083, 0, PRS_OD_U32, RW, &n->prof_acc);
  E(0x6098, 0, PRS_OD_I8, RW, &n->hm_method);
  E(0x6099, 0, PRS_OD_U8, R, &n->hs_n);
  E(0x6099, 1, PRS_OD_U32, RW, &n->hm_speed[0]);
  E(0x6099, 2, PRS_OD_U32, RW, &n->hm_speed[1]);
  E(0x609A, 0, PRS_OD_U32, RW, &n->hm_acc);
  E(0x60C2, 0, PRS_OD_U8, R, &n->ip_n);
  E(0x60C2, 1, PRS_OD_U8, RW, &n->ip_period);
  E(0x60C2, 2, PRS_OD_I8, RW, &n->ip_exp);
  E(0x60F4, 0, PRS_OD_I32, RM, &n->fe_act);
  E(0x60FF, 0, PRS_OD_I32, RWM, &n->target_vel);
  if (k > NENT) return prs_can_fail(e, PRS_CAN_EINVAL, "drivesim: object dictionary overflow (%d > %d)", k, NENT);
  return prs_od_init(&n->od, en, k, hook, n, e);
}
#undef E
#undef ES

/* ---- CiA 402 state machine -------------------------------------------- */
static void enable(dnode *n) {
  prs_dsim *s = n->sim;
  n->state = PRS_402_OPERATION_ENABLED;
  prs_ctl_reset(&s->c.ctl, &n->ctl, 0);
  n->th_demand = s->ws.x[n->axis][PRS_TH1];
  n->target_pos = clamp_i32((n->th_demand - n->zero_th1) / cnt2rad(n)); /* CSP starts where it stands */
  n->pp_goal = n->th_demand;
  n->fe_since = -1;
  n->fe_flag = 0;
}

static void cw_changed(dnode *n) {
  uint16_t cw = n->cw, prev = n->cw_prev;
  n->cw_prev = cw;
  prs_402_state st = n->state;
  if (st == PRS_402_FAULT) {
    if ((cw & 0x80) && !(prev & 0x80) && !n->stuck) {
      n->state = PRS_402_SWITCH_ON_DISABLED;
      n->err_reg = 0;
      n->err_code = 0;
      n->fe_flag = 0;
      emcy(n, 0x0000); /* error reset */
    }
    return;
  }
  if (st == PRS_402_FAULT_REACTION || st == PRS_402_NOT_READY) return;
  if (!(cw & 0x02)) { /* disable voltage */
    if (st != PRS_402_SWITCH_ON_DISABLED) n->state = PRS_402_SWITCH_ON_DISABLED;
  } else if ((cw & 0x06) == 0x02) { /* quick stop */
    if (st == PRS_402_OPERATION_ENABLED) n->state = PRS_402_QUICK_STOP;
    else if (st == PRS_402_READY || st == PRS_402_SWITCHED_ON) n->state = PRS_402_SWITCH_ON_DISABLED;
  } else if ((cw & 0x87) == 0x06) { /* shutdown */
    if (st == PRS_402_SWITCH_ON_DISABLED || st == PRS_402_SWITCHED_ON || st == PRS_402_OPERATION_ENABLED) n->state = PRS_402_READY;
  } else if ((cw & 0x8F) == 0x07) { /* switch on / disable operation */
    if (st == PRS_402_READY || st == PRS_402_OPERATION_ENABLED) n->state = PRS_402_SWITCHED_ON;
  } else if ((cw & 0x8F) == 0x0F) { /* enable operation */
    if (st == PRS_402_SWITCHED_ON || st == PRS_402_READY) enable(n);
    else if (st == PRS_402_QUICK_STOP && n->qs_option >= 5) enable(n);
  }
  if (n->state == PRS_402_OPERATION_ENABLED && st == PRS_402_OPERATION_ENABLED) {
    int rise4 = (cw & 0x10) && !(prev & 0x10);
    if (n->mode_disp == PRS_402_HM) {
      if (rise4) {
        n->hm_t0 = n->sim->tphys;
        n->ctl.w_cmd = 0;
        if (n->hm_method == 35 || n->hm_method == 37) {
          n->zero_th1 = n->sim->ws.x[n->axis][PRS_TH1];
          n->th_demand = n->zero_th1;
          n->hm_phase = 3;
        } else
          n->hm_phase = 1;
      } else if (!(cw & 0x10) && (n->hm_phase == 1 || n->hm_phase == 2)) {
        n->hm_phase = 0; /* interrupted */
        n->th_demand = n->sim->ws.x[n->axis][PRS_TH1];
      }
    } else if (n->mode_disp == PRS_402_PP && rise4)
      n->pp_goal = n->zero_th1 + n->target_pos * cnt2rad(n);
  }
}

static void update_sw(dnode *n) {
  static const uint16_t base[] = {0x0000, 0x0040, 0x0031, 0x0033, 0x0037, 0x0017, 0x001F, 0x0008, 0x0008};
  uint16_t sw = base[n->state] | 0x0200; /* remote */
  prs_dsim *s = n->sim;
  double w1 = s->ws.x[n->axis][PRS_W1], th1 = s->ws.x[n->axis][PRS_TH1];
  double r = cnt2rad(n);
  if (n->state == PRS_402_OPERATION_ENABLED) {
    switch (n->mode_disp) {
    case PRS_402_HM:
      if (n->hm_phase == 3) sw |= 0x1400;
      else if (n->hm_phase == 4) sw |= 0x2000 | (fabs(w1) < 0.5 ? 0x0400 : 0);
      else if (n->hm_phase == 0) sw |= 0x0400; /* not started or interrupted */
      break;
    case PRS_402_CSP:
      sw |= 0x1000;
      if (n->fe_flag) sw |= 0x2000;
      if (fabs(n->th_demand - th1) < 20 * r) sw |= 0x0400;
      break;
    case PRS_402_CSV:
      sw |= 0x1000;
      if (fabs(n->target_vel * r - w1) < 50 * r) sw |= 0x0400;
      break;
    case PRS_402_CST: sw |= 0x1000; break;
    case PRS_402_PP:
      if (n->fe_flag) sw |= 0x2000;
      if (n->th_demand == n->pp_goal && fabs(n->pp_goal - th1) < 20 * r) sw |= 0x0400;
      break;
    default: break;
    }
  } else if (n->state == PRS_402_QUICK_STOP && fabs(w1) < 0.5)
    sw |= 0x0400;
  n->sw = sw;
}

/* ---- physics ----------------------------------------------------------- */
static double meas_th(prs_dsim *s, int i) {
  double th = s->ws.x[i][PRS_TH1];
  if (s->c.quantise) {
    double q = 2 * M_PI / s->c.counts_per_rev;
    th = floor(th / q + 0.5) * q;
  }
  return th;
}

/* The velocity sample of one axis: sets the held current in ctl. */
static void velocity_sample(prs_dsim *s, int i, double dt) {
  const prs_controller_params *c = &s->c.ctl;
  double th = meas_th(s, i);
  double w = s->ws.x[i][PRS_W1];
  if (s->c.quantise) {
    dnode *n = &s->node[i];
    w = (th - n->thq_prev) / dt;
    n->thq_prev = th;
  }
  if (!s->has[i]) { /* no drive on this axis: something holds it where it started */
    prs_ctl_position(c, &s->hold_ctl[i], s->hold_th[i], 0, th);
    prs_ctl_velocity(c, &s->hold_ctl[i], w, dt);
    s->tau[i] = prs_ctl_torque(c, &s->hold_ctl[i]);
    return;
  }
  dnode *n = &s->node[i];
  double r = cnt2rad(n);
  switch (n->state) {
  case PRS_402_OPERATION_ENABLED:
    switch (n->mode_disp) {
    case PRS_402_CSV:
    case PRS_402_PV: n->ctl.w_cmd = n->target_vel * r; break;
    case PRS_402_CST: {
      double tq = n->target_torque * 1e-3 * n->rated_torque * 1e-3;
      double lim = n->max_torque * 1e-3 * n->rated_torque * 1e-3;
      if (tq > lim) tq = lim;
      if (tq < -lim) tq = -lim;
      double ic = tq / c->kT;
      if (ic > c->i_max) ic = c->i_max;
      if (ic < -c->i_max) ic = -c->i_max;
      n->ctl.i_cmd = ic;
      n->ctl.integ = 0;
      s->tau[i] = prs_ctl_torque(c, &n->ctl);
      return;
    }
    case PRS_402_PP: {
      double step = n->prof_vel * r * dt;
      double d = n->pp_goal - n->th_demand;
      n->th_demand += fabs(d) <= step ? d : (d > 0 ? step : -step);
      prs_ctl_position(c, &n->ctl, n->th_demand, 0, th);
      break;
    }
    case PRS_402_HM:
      if (n->hm_phase == 1) {
        int dir = (n->hm_method == -1 || n->hm_method == -3) ? 1 : -1;
        double target = dir * (double)n->hm_speed[0] * r, acc = (n->hm_acc ? (double)n->hm_acc : 1e5) * r * dt;
        double dw = target - n->ctl.w_cmd;
        n->ctl.w_cmd += fabs(dw) <= acc ? dw : (dw > 0 ? acc : -acc); /* homing acceleration 0x609A */
        /* the stop is found when the motor stalls with the current at the threshold,
         * not on the current peak of the start */
        if (fabs(n->ctl.i_cmd) >= n->cur_threshold * 1e-3 && fabs(w) < 0.3 * fabs(target)) {
          n->hm_goal = th - dir * (double)n->home_offset * r;
          n->th_demand = th;
          n->hm_phase = 2;
        } else if (s->tphys - n->hm_t0 > 4 * s->c.stroke * s->c.act.iR / fmax((double)n->hm_speed[0] * r, 1e-3) + 1.0) {
          n->hm_phase = 4; /* no stop found: homing error */
          n->th_demand = th;
        }
      } else if (n->hm_phase == 2) {
        double step = (double)n->hm_speed[1] * r * dt, d = n->hm_goal - n->th_demand;
        n->th_demand += fabs(d) <= step ? d : (d > 0 ? step : -step);
        prs_ctl_position(c, &n->ctl, n->th_demand, 0, th);
        if (n->th_demand == n->hm_goal && fabs(n->hm_goal - th) < 2 * r && fabs(w) < 0.2) {
          n->zero_th1 = n->hm_goal;
          n->hm_phase = 3;
        }
      } else
        prs_ctl_position(c, &n->ctl, n->th_demand, 0, th);
      break;
    case PRS_402_CSP: prs_ctl_position(c, &n->ctl, n->th_demand, 0, th); break;
    default: n->ctl.w_cmd = 0; break;
    }
    break;
  case PRS_402_QUICK_STOP:
    n->ctl.w_cmd = 0;
    if (fabs(w) < 0.5 && n->qs_option < 5) {
      n->state = PRS_402_SWITCH_ON_DISABLED; /* option 1/2: ramp, then switch on disabled */
      n->ctl.i_cmd = 0;
      s->tau[i] = 0;
      return;
    }
    break;
  default: /* power stage off */
    n->ctl.i_cmd = 0;
    n->ctl.integ = 0;
    s->tau[i] = 0;
    return;
  }
  prs_ctl_velocity(c, &n->ctl, w, dt);
  s->tau[i] = prs_ctl_torque(c, &n->ctl);
}

static void check_following(prs_dsim *s, dnode *n) {
  if (n->state != PRS_402_OPERATION_ENABLED) return;
  int m = n->mode_disp;
  if (m != PRS_402_CSP && m != PRS_402_PP && !(m == PRS_402_HM && n->hm_phase >= 2)) return;
  double err = (n->th_demand - s->ws.x[n->axis][PRS_TH1]) / cnt2rad(n);
  n->fe_act = clamp_i32(err);
  if (n->fe_window == 0xFFFFFFFFu || fabs(err) <= n->fe_window) {
    n->fe_since = -1;
    return;
  }
  if (n->fe_since < 0) n->fe_since = s->tphys;
  if (s->tphys - n->fe_since >= n->fe_timeout * 1e-3) {
    n->fe_flag = 1;
    enter_fault(n, 0x8611);
  }
}

static void update_actuals(prs_dsim *s) {
  for (int i = 0; i < 3; i++) {
    if (!s->has[i]) continue;
    dnode *n = &s->node[i];
    double r = cnt2rad(n);
    n->pos_act = clamp_i32((s->ws.x[i][PRS_TH1] - n->zero_th1) / r);
    n->pos_demand = clamp_i32((n->th_demand - n->zero_th1) / r);
    n->vel_act = clamp_i32(s->ws.x[i][PRS_W1] / r);
    double tq = s->tau[i] + (s->c.torque_noise > 0 ? s->c.torque_noise * nrand(s) : 0);
    n->torque_act = clamp_i16(tq / (n->rated_torque * 1e-3) * 1e3);
    double cur = s->tau[i] / s->c.ctl.kT;
    n->current_act = clamp_i16(cur / (n->rated_current * 1e-3) * 1e3);
    n->current_avg_ma = clamp_i32(cur * 1e3);
    if (n->mode_pending && s->tphys >= n->mode_t) {
      n->mode_disp = n->mode;
      n->mode_pending = 0;
      if (n->mode_disp != PRS_402_HM && (n->hm_phase == 1 || n->hm_phase == 2)) n->hm_phase = 0;
      n->th_demand = s->ws.x[i][PRS_TH1];
      n->pp_goal = n->th_demand;
      if (n->mode_disp == PRS_402_CSP) n->target_pos = n->pos_act;
    }
    update_sw(n);
  }
}

static void plant_fail(prs_dsim *s, const char *msg) {
  s->dead = 1;
  snprintf(s->err, sizeof s->err, "t = %.4f s: %.200s", s->tphys, msg);
  for (int i = 0; i < 3; i++)
    if (s->has[i] && s->node[i].state != PRS_402_FAULT) enter_fault(&s->node[i], 0xFF01);
}

static void advance(prs_dsim *s, double t) {
  if (s->dead) return;
  const double h = s->c.h;
  while (s->t0 + (double)(s->k + 1) * h <= t + 1e-12) {
    if (s->k % s->nvel == 0)
      for (int i = 0; i < 3; i++) velocity_sample(s, i, h * (double)s->nvel);
    double tau[3];
    int dirbits = 0;
    for (int i = 0; i < 3; i++) {
      tau[i] = s->tau[i];
      double w1 = s->ws.x[i][PRS_W1];
      if (s->c.coulomb > 0) tau[i] -= s->c.coulomb * tanh(w1 / 0.05);
      /* hard stops at s_home -/+ stroke, seen through the motor shaft */
      double sl = s->ws.s[i] - s->model.s_home, lim = s->c.stroke;
      double over = sl > lim ? sl - lim : sl < -lim ? sl + lim : 0;
      if (over != 0) tau[i] -= (2e5 * over + 200 * s->ws.sd[i]) / s->c.act.iR;
      if (s->ws.sd[i] < 0) dirbits |= 1 << i;
    }
    const prs_plant *pl = &s->plant[s->nplants > 1 ? dirbits : 0];
    prs_error pe;
    if (prs_plant_step(pl, &s->ws, tau, &pe)) {
      plant_fail(s, pe.msg);
      return;
    }
    s->k++;
    s->tphys = s->t0 + (double)s->k * h;
    for (int i = 0; i < 3; i++)
      if (s->has[i]) check_following(s, &s->node[i]);
  }
  update_actuals(s);
}

/* ---- PDOs ---------------------------------------------------------------- */
static void send_tpdo(dnode *n, pdo_t *p) {
  prs_can_frame f = {0};
  f.id = p->cob & 0x7FF;
  int pos = 0;
  for (int i = 0; i < p->nmap; i++) {
    uint8_t buf[8];
    size_t len = 0;
    uint32_t m = p->map[i];
    if (prs_od_read(&n->od, (uint16_t)(m >> 16), (uint8_t)(m >> 8), buf, sizeof buf, &len) || pos + (int)len > 8) return;
    memcpy(f.data + pos, buf, len);
    pos += (int)len;
  }
  f.len = (uint8_t)pos;
  dsend(n, &f);
}

static void apply_rpdo(dnode *n, pdo_t *p, const prs_can_frame *f) {
  int pos = 0, need = 0;
  for (int i = 0; i < p->nmap; i++) need += (int)(p->map[i] & 0xFF) / 8;
  if (f->len < need) {
    enter_fault(n, 0x8210); /* PDO not processed due to length error */
    return;
  }
  for (int i = 0; i < p->nmap; i++) {
    uint32_t m = p->map[i];
    const prs_od_entry *en = prs_od_find(&n->od, (uint16_t)(m >> 16), (uint8_t)(m >> 8), NULL);
    int len = (int)(m & 0xFF) / 8;
    if (en) prs_od_write_internal(&n->od, en, f->data + pos, (size_t)len);
    pos += len;
  }
}

static void on_sync(dnode *n) {
  if (n->nmt != PRS_NMT_S_OPERATIONAL) return;
  for (int k = 0; k < 4; k++) {
    pdo_t *p = &n->tpdo[k];
    if ((p->cob & 0x80000000u) || p->trans == 0 || p->trans > 240) continue;
    if (++p->count >= p->trans) {
      p->count = 0;
      send_tpdo(n, p);
    }
  }
  for (int k = 0; k < 4; k++) {
    pdo_t *p = &n->rpdo[k];
    if (p->has_pending) {
      p->has_pending = 0;
      apply_rpdo(n, p, &p->pending);
    }
  }
  update_sw(n);
}

/* ---- NMT, heartbeat ------------------------------------------------------ */
static void bootup(dnode *n, double now) {
  prs_can_frame f = {0};
  f.id = 0x700u + n->id;
  f.len = 1;
  f.data[0] = 0;
  dsend(n, &f);
  n->nmt = PRS_NMT_S_PREOP;
  n->next_hb = now + n->hb_ms * 1e-3;
  n->booted = 1;
}

static void on_nmt(dnode *n, const prs_can_frame *f, double now) {
  if (f->len < 2 || (f->data[1] != 0 && f->data[1] != n->id)) return;
  switch (f->data[0]) {
  case PRS_NMT_START: n->nmt = PRS_NMT_S_OPERATIONAL; break;
  case PRS_NMT_STOP: n->nmt = PRS_NMT_S_STOPPED; break;
  case PRS_NMT_PREOP: n->nmt = PRS_NMT_S_PREOP; break;
  case PRS_NMT_RESET:
    node_defaults(n, 0);
    n->sdo.active = 0;
    bootup(n, now);
    update_sw(n);
    break;
  case PRS_NMT_RESET_COMM:
    node_defaults(n, 1);
    n->sdo.active = 0;
    bootup(n, now);
    break;
  default: break;
  }
}

static void handle(prs_dsim *s, const prs_can_frame *f, double now) {
  if (f->id & (PRS_CAN_EFF | PRS_CAN_RTR | PRS_CAN_ERR)) return;
  for (int i = 0; i < 3; i++) {
    if (!s->has[i]) continue;
    dnode *n = &s->node[i];
    if ((f->id & 0x780) == 0x700 && f->len >= 1)
      for (int k = 0; k < 2; k++)
        if (n->hbc[k] && (n->hbc[k] >> 16 & 0x7F) == (f->id & 0x7F)) n->hbc_last[k] = now;
    if (f->id == 0) on_nmt(n, f, now);
    else if (f->id == 0x80) on_sync(n);
    else if (f->id == 0x600u + n->id) {
      if (n->nmt == PRS_NMT_S_STOPPED || n->inj_nosdo) continue;
      prs_can_frame rsp;
      if (prs_sdo_server_rx(&n->sdo, &n->od, n->id, f, &rsp)) dsend(n, &rsp);
      update_sw(n);
    } else if (n->nmt == PRS_NMT_S_OPERATIONAL)
      for (int k = 0; k < 4; k++) {
        pdo_t *p = &n->rpdo[k];
        if ((p->cob & 0x80000000u) || f->id != (p->cob & 0x7FF)) continue;
        if (p->trans <= 240) {
          p->pending = *f;
          p->has_pending = 1;
        } else {
          apply_rpdo(n, p, f);
          update_sw(n);
        }
      }
  }
}

static void timers(prs_dsim *s, double now) {
  for (int i = 0; i < 3; i++) {
    if (!s->has[i]) continue;
    dnode *n = &s->node[i];
    if (n->hb_ms && now >= n->next_hb - 1e-9) {
      if (!n->inj_nohb) {
        prs_can_frame f = {0};
        f.id = 0x700u + n->id;
        f.len = 1;
        f.data[0] = n->nmt;
        dsend(n, &f);
      }
      n->next_hb += n->hb_ms * 1e-3;
      if (n->next_hb < now) n->next_hb = now + n->hb_ms * 1e-3;
    }
    for (int k = 0; k < 2; k++) {
      double tmo = (n->hbc[k] & 0xFFFF) * 1e-3;
      if (n->hbc[k] && tmo > 0 && n->hbc_last[k] >= 0 && now - n->hbc_last[k] > tmo + 1e-9) {
        n->hbc_last[k] = -1; /* reported once; monitoring resumes with the next heartbeat */
        if (n->state != PRS_402_FAULT) enter_fault(n, 0x8130); /* heartbeat error: the drive stops by itself */
        else emcy(n, 0x8130);
      }
    }
    if (n->nmt != PRS_NMT_S_OPERATIONAL) continue;
    for (int k = 0; k < 4; k++) {
      pdo_t *p = &n->tpdo[k];
      if ((p->cob & 0x80000000u) || p->trans < 254 || !p->event) continue;
      if (now >= p->next_t - 1e-9) {
        send_tpdo(n, p);
        p->next_t = now + p->event * 1e-3;
      }
    }
  }
}

static void apply_scheduled(prs_dsim *s, double now) {
  int k = 0;
  while (k < s->nsched && s->sched[k].t <= now) {
    prs_dsim_inject(s, s->sched[k].node, (prs_dsim_fault)s->sched[k].fault, s->sched[k].code, NULL);
    k++;
  }
  if (k) {
    memmove(s->sched, s->sched + k, (size_t)(s->nsched - k) * sizeof s->sched[0]);
    s->nsched -= k;
  }
}

void prs_dsim_step(prs_dsim *s, double now) {
  if (!s->started) {
    s->started = 1;
    s->t0 = s->tphys = now;
    for (int i = 0; i < 3; i++)
      if (s->has[i]) bootup(&s->node[i], now);
  }
  prs_can_frame f;
  while (prs_can_recv(s->t, &f, NULL) > 0) {
    double ft = f.t < now ? f.t : now;
    advance(s, ft);
    handle(s, &f, ft);
  }
  advance(s, now);
  apply_scheduled(s, now);
  timers(s, now);
}

double prs_dsim_next_event(prs_dsim *s, double now) {
  double t = s->nsched ? s->sched[0].t : INFINITY;
  if (!s->started) return now;
  for (int i = 0; i < 3; i++) {
    if (!s->has[i]) continue;
    dnode *n = &s->node[i];
    if (n->hb_ms && n->next_hb < t) t = n->next_hb;
    if (n->mode_pending && n->mode_t < t) t = n->mode_t;
    for (int k = 0; k < 2; k++)
      if (n->hbc[k] && n->hbc_last[k] >= 0) {
        double d = n->hbc_last[k] + (n->hbc[k] & 0xFFFF) * 1e-3 + 2e-6;
        if (d < t) t = d;
      }
    if (n->nmt == PRS_NMT_S_OPERATIONAL)
      for (int k = 0; k < 4; k++) {
        pdo_t *p = &n->tpdo[k];
        if (!(p->cob & 0x80000000u) && p->trans >= 254 && p->event && p->next_t < t) t = p->next_t;
      }
    /* an enabled drive can fault (following error) between frames: look every ms */
    if (!s->dead && (n->state == PRS_402_OPERATION_ENABLED || n->state == PRS_402_QUICK_STOP) && s->tphys + 1e-3 < t) t = s->tphys + 1e-3;
  }
  return t < now ? now : t;
}

static void agent_step(void *ctx, double now) { prs_dsim_step(ctx, now); }
static double agent_next(void *ctx, double now) { return prs_dsim_next_event(ctx, now); }

int prs_dsim_attach_vbus(prs_dsim *s, prs_can_err *e) {
  prs_vbus *b = prs_vbus_of(s->t);
  if (!b) return prs_can_fail(e, PRS_CAN_EINVAL, "drivesim: %s is not a virtual bus (lockstep needs one)", s->t->name);
  prs_vbus_agent a = {agent_step, agent_next, s};
  if (prs_vbus_add_agent(b, &a, e)) return PRS_CAN_EINVAL;
  s->vbus = b;
  return 0;
}

/* ---- life cycle ----------------------------------------------------------- */
#define D(field, ty, lo_, hi_, u_, d_) \
  {.name = #field, .offset = offsetof(prs_dsim_config, field), .unit = u_, .doc = d_, .type = ty, .lo = lo_, .hi = hi_}
const prs_param_info prs_dsim_param_table[] = {
    D(h, PRS_PT_DOUBLE, 1e-6, 1e-3, "s", "plant integration step (T_vel must be a multiple)"),
    D(counts_per_rev, PRS_PT_DOUBLE, 4, 1e9, "increments", "encoder increments per motor turn"),
    D(rated_torque, PRS_PT_U32, 1, 1e9, "mN m", "0x6076 motor rated torque"),
    D(rated_current, PRS_PT_U32, 1, 1e9, "mA", "0x6075 motor rated current"),
    D(stroke, PRS_PT_DOUBLE, 1e-4, 0.05, "m", "hard stops at s_home -/+ stroke"),
    D(heartbeat_ms, PRS_PT_U16, 0, 65535, "ms", "0x1017 producer heartbeat time at power-on"),
    D(coulomb, PRS_PT_DOUBLE, 0, 10, "N m", "Coulomb friction at the motor"),
    D(kt_neg, PRS_PT_DOUBLE, 0.01, 10, "-", "belt stiffness factor moving in -s"),
    D(torque_noise, PRS_PT_DOUBLE, 0, 10, "N m", "reported torque noise (standard deviation)"),
    D(quantise, PRS_PT_BOOL, 0, 1, "", "drive loops see the encoder in whole increments"),
    {.name = NULL}};
#undef D

void prs_dsim_config_default(prs_dsim_config *c) {
  memset(c, 0, sizeof *c);
  c->nodes[0] = 1;
  c->nodes[1] = 2;
  c->nodes[2] = 3;
  prs_actuator_params_default(&c->act);
  prs_controller_params_default(&c->ctl);
  c->h = 2.5e-4;
  c->counts_per_rev = 4096;
  c->rated_torque = 177;
  c->rated_current = 5860;
  c->stroke = 5e-3;
  c->heartbeat_ms = 0;
  c->kt_neg = 1;
  c->seed = 1;
}

prs_dsim *prs_dsim_new(const prs_dsim_config *c, prs_can_transport *t, prs_can_err *e) {
  if (!(c->h > 0 && c->h <= 1e-3)) {
    prs_can_fail(e, PRS_CAN_EINVAL, "drivesim: step h = %g s must be in (0, 1 ms]", c->h);
    return NULL;
  }
  if (!(c->counts_per_rev >= 4 && c->counts_per_rev <= 1e9)) {
    prs_can_fail(e, PRS_CAN_EINVAL, "drivesim: counts_per_rev = %g must be in [4, 1e9]", c->counts_per_rev);
    return NULL;
  }
  if (!(c->stroke > 0 && c->stroke < 0.05) || !(c->kt_neg > 0 && c->kt_neg <= 10) || !(c->coulomb >= 0) || !(c->torque_noise >= 0) ||
      !c->rated_torque || !c->rated_current) {
    prs_can_fail(e, PRS_CAN_EINVAL, "drivesim: stroke (0..50 mm), kt_neg (0..10], coulomb >= 0, torque_noise >= 0, rated torque/current > 0 required");
    return NULL;
  }
  int any = 0;
  for (int i = 0; i < 3; i++) {
    if (c->nodes[i] < 0 || c->nodes[i] > 127) {
      prs_can_fail(e, PRS_CAN_EINVAL, "drivesim: node id %d of axis %d (1..127, 0 = none)", c->nodes[i], i + 1);
      return NULL;
    }
    for (int j = 0; j < i; j++)
      if (c->nodes[i] && c->nodes[i] == c->nodes[j]) {
        prs_can_fail(e, PRS_CAN_EINVAL, "drivesim: node id %d given twice", c->nodes[i]);
        return NULL;
      }
    any |= c->nodes[i] != 0;
  }
  if (!any) {
    prs_can_fail(e, PRS_CAN_EINVAL, "drivesim: no node ids");
    return NULL;
  }
  prs_error pe;
  long nvel = 1;
  if (c->ctl.T_vel > 0 && prs_ctl_ratio(c->ctl.T_vel, c->h, "drivesim: velocity loop T_vel / step h", &nvel, &pe)) {
    prs_can_fail(e, PRS_CAN_EINVAL, "%s", pe.msg);
    return NULL;
  }
  if (prs_controller_params_validate(&c->ctl, &pe)) {
    prs_can_fail(e, PRS_CAN_EINVAL, "drivesim: %s", pe.msg);
    return NULL;
  }
  prs_dsim *s = calloc(1, sizeof *s);
  if (!s) {
    prs_can_fail(e, PRS_CAN_EIO, "drivesim: out of memory");
    return NULL;
  }
  s->c = *c;
  s->t = t;
  s->nvel = nvel;
  s->rng = c->seed ? c->seed * 0x9E3779B97F4A7C15ull : 0x9E3779B97F4A7C15ull;
  prs_params p;
  if (c->model) s->model = *c->model;
  else {
    prs_params_default(&p);
    if (prs_model_init(&s->model, &p, &pe)) goto fail_pe;
  }
  s->nplants = c->kt_neg != 1 ? 8 : 1;
  for (int k = 0; k < s->nplants; k++) {
    prs_actuator_params act[3];
    for (int i = 0; i < 3; i++) {
      act[i] = c->act;
      if (k & (1 << i)) act[i].kt *= c->kt_neg;
    }
    if (prs_plant_init(&s->plant[k], &s->model, act, PRS_COUPLED, c->h, NULL, &pe)) goto fail_pe;
  }
  double tau0[3];
  if (prs_plant_reset(&s->plant[0], &s->ws, NULL, tau0, &pe)) goto fail_pe;
  for (int i = 0; i < 3; i++) {
    s->has[i] = c->nodes[i] != 0;
    s->hold_th[i] = s->ws.x[i][PRS_TH1];
    prs_ctl_reset(&c->ctl, &s->hold_ctl[i], tau0[i] / c->ctl.kT);
    s->tau[i] = s->has[i] ? 0 : tau0[i];
    if (!s->has[i]) continue;
    dnode *n = &s->node[i];
    n->sim = s;
    n->axis = i;
    n->id = (uint8_t)c->nodes[i];
    node_defaults(n, 0);
    n->thq_prev = meas_th(s, i);
    if (build_od(n, e)) {
      free(s);
      return NULL;
    }
    update_sw(n);
  }
  update_actuals(s);
  return s;
fail_pe:
  prs_can_fail(e, PRS_CAN_EINVAL, "drivesim: %s", pe.msg);
  free(s);
  return NULL;
}

void prs_dsim_free(prs_dsim *s) {
  if (!s) return;
  if (s->vbus) prs_vbus_remove_agent(s->vbus, s);
  free(s);
}

static dnode *find_node(prs_dsim *s, int node) {
  for (int i = 0; i < 3; i++)
    if (s->has[i] && s->node[i].id == node) return &s->node[i];
  return NULL;
}

int prs_dsim_inject(prs_dsim *s, int node, prs_dsim_fault f, uint16_t code, prs_can_err *e) {
  dnode *n = find_node(s, node);
  if (!n) return prs_can_fail(e, PRS_CAN_EINVAL, "drivesim: no simulated drive with node id %d", node);
  switch (f) {
  case PRS_DSIM_NO_HEARTBEAT: n->inj_nohb = 1; break;
  case PRS_DSIM_NO_SDO: n->inj_nosdo = 1; break;
  case PRS_DSIM_SILENT: n->inj_silent = 1; break;
  case PRS_DSIM_EMCY: enter_fault(n, code ? code : 0x2310); break;
  case PRS_DSIM_FOLLOWING_ERROR: n->fe_flag = 1; enter_fault(n, 0x8611); break;
  case PRS_DSIM_STUCK_FAULT: n->stuck = 1; enter_fault(n, code ? code : 0x4210); break;
  case PRS_DSIM_CLEAR: n->inj_nohb = n->inj_nosdo = n->inj_silent = n->stuck = 0; break;
  default: return prs_can_fail(e, PRS_CAN_EINVAL, "drivesim: unknown fault %d", (int)f);
  }
  update_sw(n);
  return 0;
}

int prs_dsim_inject_at(prs_dsim *s, double t, int node, prs_dsim_fault f, uint16_t code, prs_can_err *e) {
  if (!find_node(s, node)) return prs_can_fail(e, PRS_CAN_EINVAL, "no simulated drive with node id %d", node);
  if (f < PRS_DSIM_NO_HEARTBEAT || f > PRS_DSIM_CLEAR) return prs_can_fail(e, PRS_CAN_EINVAL, "unknown fault %d", (int)f);
  if (!isfinite(t)) return prs_can_fail(e, PRS_CAN_EINVAL, "fault time %g is not finite", t);
  if (s->nsched >= PRS_DSIM_MAX_SCHEDULED)
    return prs_can_fail(e, PRS_CAN_EINVAL, "%d faults already scheduled (the limit)", PRS_DSIM_MAX_SCHEDULED);
  int k = s->nsched;
  while (k > 0 && s->sched[k - 1].t > t) k--;
  memmove(s->sched + k + 1, s->sched + k, (size_t)(s->nsched - k) * sizeof s->sched[0]);
  s->sched[k].t = t;
  s->sched[k].node = node;
  s->sched[k].fault = (int)f;
  s->sched[k].code = code;
  s->nsched++;
  return 0;
}

void prs_dsim_unschedule(prs_dsim *s) { s->nsched = 0; }
int prs_dsim_pending(const prs_dsim *s) { return s->nsched; }

int prs_dsim_fault_parse(const char *name) {
  static const char *const nm[] = {"no_heartbeat", "no_sdo", "silent", "emcy", "following_error", "stuck_fault", "clear"};
  for (int i = 0; i < 7; i++)
    if (!strcmp(name, nm[i])) return i + 1;
  return -1;
}

int prs_dsim_axis_get(const prs_dsim *s, int axis, prs_dsim_axis *o) {
  if (axis < 0 || axis > 2) return -1;
  o->s = s->ws.s[axis];
  o->sd = s->ws.sd[axis];
  o->th1 = s->ws.x[axis][PRS_TH1];
  o->w1 = s->ws.x[axis][PRS_W1];
  o->torque = s->tau[axis];
  o->force = s->ws.F[axis];
  o->state = s->has[axis] ? (int)s->node[axis].state : -1;
  o->mode = s->has[axis] ? s->node[axis].mode_disp : 0;
  o->nmt = s->has[axis] ? s->node[axis].nmt : 0;
  return 0;
}

double prs_dsim_time(const prs_dsim *s) { return s->tphys; }
const prs_model *prs_dsim_model(const prs_dsim *s) { return &s->model; }
const char *prs_dsim_error(const prs_dsim *s) { return s->err; }
