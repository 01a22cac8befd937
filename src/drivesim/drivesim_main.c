/* drivesim_main.c — prsh-drivesim: the simulated drives as a standalone
 * real-time process on a real CAN interface (vcan0 in the VM tests, or a
 * USB adapter looped to the host's), so prsh and any other CANopen tool
 * (python-canopen, candump) can talk to them exactly as to the prototype.
 *
 * The loop sleeps in poll() on the CAN socket and stdin until a frame, a
 * command or the simulator's next event (heartbeat, timer) is due, then
 * lets the simulator integrate up to the monotonic clock. Faults are
 * injected with --inject node:fault[:code][@t] (scheduled in the simulator
 * at t s after start, prs_dsim_inject_at) or by lines on stdin
 * ("2 no_heartbeat", "1 emcy 0x2310", "3 clear").
 *
 * The options are the name tables' (prs_dsim_param_table, and the
 * actuator and controller tables of prs.sim): --opt name=value sets any of
 * them with its type and range checked, exactly as
 * prs.drivesim.attach{name = value} does; the short flags (--heartbeat,
 * --coulomb, ...) are spellings of the same names. */
#include "prs_cia402.h"
#include "prs_drivesim.h"
#include "prs_names.h"
#include "prs_plant_file.h"

#include <errno.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static volatile sig_atomic_t stop;
static void on_signal(int sig) {
  (void)sig;
  stop = 1;
}

/* The tables an option name is looked up in, and the struct each fills. */
typedef struct {
  const prs_param_info *table;
  void *base;
} optset;

static void names(char *buf, size_t cap) {
  const prs_param_info *tabs[] = {prs_dsim_param_table, prs_actuator_param_table, prs_controller_param_table};
  size_t n = 0;
  buf[0] = 0;
  for (int t = 0; t < 3; t++)
    for (const prs_param_info *p = tabs[t]; p->name && n < cap; p++) n += (size_t)snprintf(buf + n, cap - n, "%s%s", n ? " " : "", p->name);
}

/* name=value into the first table that knows name: 0, or -1 with the reason. */
static int set_opt(prs_dsim_config *c, const char *name, const char *value, char *why, size_t cap) {
  const optset sets[] = {{prs_dsim_param_table, c}, {prs_actuator_param_table, &c->act}, {prs_controller_param_table, &c->ctl}};
  for (int k = 0; k < 3; k++) {
    const prs_param_info *pi = prs_param_find(sets[k].table, name);
    if (!pi) continue;
    char *end;
    double v = strtod(value, &end);
    if (end == value || *end) {
      snprintf(why, cap, "%s: '%s' is not a number", name, value);
      return -1;
    }
    prs_error e;
    if (prs_param_set(pi, sets[k].base, v, "", &e)) {
      snprintf(why, cap, "%s", e.msg);
      return -1;
    }
    return 0;
  }
  char known[1024];
  names(known, sizeof known);
  snprintf(why, cap, "unknown option '%s' (known: %s)", name, known);
  return -1;
}

static void usage(FILE *f) {
  char known[1024];
  names(known, sizeof known);
  fprintf(f,
          "usage: prsh-drivesim --bus socketcan:<ifname> [--nodes 1,2,3] [options]\n"
          "  simulated CiA 402 drives (one per axis of the 3PRS manipulator) in real time\n"
          "  --nodes a,b,c        node ids of axes 1..3 (0 = no drive on that axis); default 1,2,3\n"
          "  --opt name=value     any option of prs.drivesim.attach by its name (repeatable):\n"
          "                       %s\n"
          "  --heartbeat ms       = --opt heartbeat_ms=ms: heartbeat period at power-on (0x1017), default 0\n"
          "  --coulomb Nm         = --opt coulomb=Nm: Coulomb friction at the motor (default 0)\n"
          "  --kt-neg f           = --opt kt_neg=f: belt stiffness factor when moving in -s (default 1)\n"
          "  --quantise           = --opt quantise=1: drive loops see whole encoder increments\n"
          "  --h s                = --opt h=s: plant step (default 0.00025; T_vel 0.0005 must be a multiple)\n"
          "  --torque-noise Nm    = --opt torque_noise=Nm: std of the reported torque (default 0)\n"
          "  --seed n             seed of the perturbations (default 1, or the plant file's)\n"
          "  --plant FILE         the simulated machine from a plant file (prs.plant's plant:save):\n"
          "                       geometry, actuators and effects; the options above apply where\n"
          "                       the plant leaves an effect off\n"
          "  --inject n:fault[:code][@t]  at t s after start (default 0): no_heartbeat, no_sdo,\n"
          "                       silent, emcy (code = EMCY code), following_error, stuck_fault,\n"
          "                       clear, sdo_late (code = answer delay in ms, default 200) (repeatable)\n"
          "  --duration s         exit after s seconds (default: run until SIGINT/SIGTERM)\n"
          "  --candump file       log every frame in candump -l format\n"
          "  stdin lines \"<node> <fault> [code]\" inject faults while running.\n"
          "  The drives model 0x1016 (heartbeat consumer), 0x1029:1, 0x6007, RPDO deadlines\n"
          "  (0x1400+n:5) and 0x607D software limits: see doc/guide.md, the drive simulator.\n",
          known);
}

typedef struct {
  int node, fault;
  unsigned code;
  double at;
} inj_t;

static int parse_inject(const char *s, inj_t *o) {
  char name[32] = {0};
  const char *c1 = strchr(s, ':');
  if (!c1) return -1;
  o->node = atoi(s);
  const char *p = c1 + 1;
  size_t k = 0;
  while (*p && *p != ':' && *p != '@' && k < sizeof name - 1) name[k++] = *p++;
  o->fault = prs_dsim_fault_parse(name);
  if (o->fault < 0) return -1;
  o->code = 0;
  o->at = 0;
  if (*p == ':') o->code = (unsigned)strtoul(p + 1, (char **)&p, 0);
  if (*p == '@') o->at = strtod(p + 1, (char **)&p);
  return *p ? -1 : 0;
}

/* The short flags: other spellings of table names. */
static const char *flag_name(const char *flag) {
  static const char *const map[][2] = {{"--heartbeat", "heartbeat_ms"}, {"--coulomb", "coulomb"}, {"--kt-neg", "kt_neg"},
                                       {"--quantise", "quantise"},      {"--h", "h"},             {"--torque-noise", "torque_noise"}};
  for (size_t k = 0; k < sizeof map / sizeof map[0]; k++)
    if (!strcmp(flag, map[k][0])) return map[k][1];
  return NULL;
}

int main(int argc, char **argv) {
  const char *bus = NULL, *dump = NULL;
  double duration = INFINITY;
  prs_dsim_config c;
  prs_dsim_config_default(&c);
  static prs_plant_desc plant; /* --plant FILE */
  int seed_given = 0;
  inj_t inj[32];
  int ninj = 0;
  for (int i = 1; i < argc; i++) {
    const char *a = argv[i];
    const char *v = i + 1 < argc ? argv[i + 1] : NULL;
#define NEED()                                                                  \
  do {                                                                          \
    if (!v) {                                                                   \
      fprintf(stderr, "prsh-drivesim: %s needs a value\n", a);                  \
      return 2;                                                                 \
    }                                                                           \
    i++;                                                                        \
  } while (0)
    if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
      usage(stdout);
      return 0;
    } else if (!strcmp(a, "--bus")) {
      NEED();
      bus = v;
    } else if (!strcmp(a, "--nodes")) {
      NEED();
      int n[3] = {0, 0, 0}, k = 0;
      const char *p = v;
      while (*p && k < 3) {
        char *end;
        long x = strtol(p, &end, 10);
        if (end == p || x < 0 || x > 127) {
          fprintf(stderr, "prsh-drivesim: --nodes %s: node ids are 0..127, comma separated\n", v);
          return 2;
        }
        n[k++] = (int)x;
        p = *end == ',' ? end + 1 : end;
        if (*end && *end != ',') {
          fprintf(stderr, "prsh-drivesim: --nodes %s: unexpected '%c'\n", v, *end);
          return 2;
        }
      }
      memcpy(c.nodes, n, sizeof n);
    } else if (!strcmp(a, "--opt") || flag_name(a)) {
      char why[1400], name[64];
      const char *val;
      if (!strcmp(a, "--opt")) {
        NEED();
        const char *eq = strchr(v, '=');
        if (!eq || eq == v || (size_t)(eq - v) >= sizeof name) {
          fprintf(stderr, "prsh-drivesim: --opt %s: expected name=value\n", v);
          return 2;
        }
        memcpy(name, v, (size_t)(eq - v));
        name[eq - v] = 0;
        val = eq + 1;
      } else {
        snprintf(name, sizeof name, "%s", flag_name(a));
        if (!strcmp(name, "quantise")) val = "1";
        else {
          NEED();
          val = v;
        }
      }
      if (set_opt(&c, name, val, why, sizeof why)) {
        fprintf(stderr, "prsh-drivesim: %s: %s\n", a, why);
        return 2;
      }
    } else if (!strcmp(a, "--seed")) {
      NEED();
      c.seed = strtoull(v, NULL, 0);
      seed_given = 1;
    } else if (!strcmp(a, "--plant")) {
      NEED();
      prs_error pe;
      if (prs_plant_load(v, &plant, &pe)) {
        fprintf(stderr, "prsh-drivesim: --plant: %s\n", pe.msg);
        return 2;
      }
      c.plant_desc = &plant;
    } else if (!strcmp(a, "--duration")) {
      NEED();
      duration = atof(v);
    } else if (!strcmp(a, "--candump")) {
      NEED();
      dump = v;
    } else if (!strcmp(a, "--inject")) {
      NEED();
      if (ninj == 32 || parse_inject(v, &inj[ninj])) {
        fprintf(stderr, "prsh-drivesim: --inject %s: expected node:fault[:code][@t] with fault one of " PRS_DSIM_FAULT_NAMES "\n", v);
        return 2;
      }
      ninj++;
    } else {
      fprintf(stderr, "prsh-drivesim: unknown argument '%s'\n", a);
      usage(stderr);
      return 2;
    }
  }
  if (c.plant_desc && !seed_given) c.seed = plant.seed;
  if (!bus) {
    fprintf(stderr, "prsh-drivesim: --bus socketcan:<ifname> is required\n");
    usage(stderr);
    return 2;
  }
  if (!strcmp(bus, "virtual")) {
    fprintf(stderr, "prsh-drivesim: a virtual bus lives inside one process; in prsh use prs.drivesim.attach(bus, {...})\n");
    return 2;
  }
  prs_can_err e;
  prs_can_transport *t = prs_can_open(bus, &e);
  if (!t) {
    fprintf(stderr, "prsh-drivesim: %s\n", e.msg);
    return 1;
  }
  FILE *df = NULL;
  if (dump) {
    df = fopen(dump, "w");
    if (!df) {
      fprintf(stderr, "prsh-drivesim: --candump %s: %s\n", dump, strerror(errno));
      prs_can_close(t);
      return 1;
    }
    t->trace = df;
  }
  prs_dsim *s = prs_dsim_new(&c, t, &e);
  if (!s) {
    fprintf(stderr, "prsh-drivesim: %s\n", e.msg);
    prs_can_close(t);
    return 1;
  }
  struct sigaction sa;
  memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, NULL);
  sigaction(SIGTERM, &sa, NULL);
  fprintf(stderr, "prsh-drivesim: nodes %d,%d,%d on %s\n", c.nodes[0], c.nodes[1], c.nodes[2], t->name);
  double t0 = prs_can_now(t);
  for (int k = 0; k < ninj; k++) {
    if (prs_dsim_inject_at(s, t0 + inj[k].at, inj[k].node, (prs_dsim_fault)inj[k].fault, (uint16_t)inj[k].code, &e)) {
      fprintf(stderr, "prsh-drivesim: --inject on node %d: %s\n", inj[k].node, e.msg);
      prs_dsim_free(s);
      prs_can_close(t);
      return 2;
    }
    fprintf(stderr, "prsh-drivesim: %s on node %d scheduled at t = %.3f s\n", prs_dsim_fault_name(inj[k].fault), inj[k].node, inj[k].at);
  }
  int fd = prs_socketcan_fd(t), use_stdin = 1, warned = 0;
  int seen_state[3] = {-1, -1, -1}, seen_nmt[3] = {-1, -1, -1};
  char line[256];
  size_t ll = 0;
  while (!stop) {
    double now = prs_can_now(t);
    if (now - t0 >= duration) break;
    prs_dsim_step(s, now);
    for (int i = 0; i < 3; i++) {
      prs_dsim_axis a;
      if (!c.nodes[i] || prs_dsim_axis_get(s, i, &a)) continue;
      if (a.state != seen_state[i] && seen_state[i] >= 0)
        fprintf(stderr, "prsh-drivesim: t = %.3f s: node %d: %s -> %s\n", now - t0, c.nodes[i], prs_402_state_name((prs_402_state)seen_state[i]),
                prs_402_state_name((prs_402_state)a.state));
      if (a.nmt != seen_nmt[i] && seen_nmt[i] >= 0)
        fprintf(stderr, "prsh-drivesim: t = %.3f s: node %d: NMT %s -> %s\n", now - t0, c.nodes[i], prs_nmt_state_name(seen_nmt[i]), prs_nmt_state_name(a.nmt));
      seen_state[i] = a.state;
      seen_nmt[i] = a.nmt;
    }
    double lag = prs_can_now(t) - now;
    if (lag > 0.05 && !warned) {
      warned = 1;
      fprintf(stderr, "prsh-drivesim: warning: one step of the simulation took %.0f ms of wall time: slower than real time on this machine (try --h 0.0005)\n", lag * 1e3);
    }
    double next = prs_dsim_next_event(s, now);
    if (t0 + duration < next) next = t0 + duration;
    double wait = next - prs_can_now(t);
    if (wait > 0.01) wait = 0.01; /* keep the plant close to the wall clock between frames */
    struct pollfd p[2] = {{fd, POLLIN, 0}, {0, POLLIN, 0}};
    int r = poll(p, use_stdin ? 2 : 1, wait > 0 ? (int)ceil(wait * 1e3) : 0);
    if (r > 0 && use_stdin && (p[1].revents & (POLLIN | POLLHUP))) {
      ssize_t n = read(0, line + ll, sizeof line - 1 - ll);
      if (n <= 0) use_stdin = 0;
      else {
        ll += (size_t)n;
        line[ll] = 0;
        char *nl;
        while ((nl = strchr(line, '\n'))) {
          *nl = 0;
          int node;
          char name[32];
          int code = 0;
          int k = sscanf(line, "%d %31s %i", &node, name, &code);
          int f = k >= 2 ? prs_dsim_fault_parse(name) : -1;
          if (f < 0) fprintf(stderr, "prsh-drivesim: stdin '%s': expected \"<node> <fault> [code]\"\n", line);
          else if (prs_dsim_inject(s, node, (prs_dsim_fault)f, (uint16_t)code, &e)) fprintf(stderr, "prsh-drivesim: %s\n", e.msg);
          else fprintf(stderr, "prsh-drivesim: injected %s on node %d\n", name, node);
          size_t rest = ll - (size_t)(nl + 1 - line);
          memmove(line, nl + 1, rest + 1);
          ll = rest;
        }
        if (ll >= sizeof line - 1) ll = 0;
      }
    }
  }
  if (*prs_dsim_error(s)) fprintf(stderr, "prsh-drivesim: plant stopped: %s\n", prs_dsim_error(s));
  prs_dsim_free(s);
  prs_can_close(t);
  if (df) fclose(df);
  return 0;
}
