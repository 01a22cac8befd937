/* drivesim_main.c — prsh-drivesim: the simulated drives as a standalone
 * real-time process on a real CAN interface (vcan0 in the VM tests, or a
 * USB adapter looped to the host's), so prsh and any other CANopen tool
 * (python-canopen, candump) can talk to them exactly as to the prototype.
 *
 * The loop sleeps in poll() on the CAN socket and stdin until a frame, a
 * command or the simulator's next event (heartbeat, timer) is due, then
 * lets the simulator integrate up to the monotonic clock. Faults are
 * injected with --inject node:fault[:code][@t] or by lines on stdin
 * ("2 no_heartbeat", "1 emcy 0x2310", "3 clear"). */
#include "prs_drivesim.h"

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

static void usage(FILE *f) {
  fprintf(f,
          "usage: prsh-drivesim --bus socketcan:<ifname> [--nodes 1,2,3] [options]\n"
          "  simulated CiA 402 drives (one per axis of the 3PRS manipulator) in real time\n"
          "  --nodes a,b,c        node ids of axes 1..3 (0 = no drive on that axis); default 1,2,3\n"
          "  --heartbeat ms       heartbeat period at power-on (0x1017), default 0\n"
          "  --coulomb Nm         Coulomb friction at the motor (perturbation, default 0)\n"
          "  --kt-neg f           belt stiffness factor when moving in -s (default 1)\n"
          "  --quantise           drive loops see whole encoder increments\n"
          "  --h s                plant step (default 0.00025; the velocity loop period 0.0005 must be a multiple)\n"
          "  --torque-noise Nm    standard deviation of the reported torque (default 0)\n"
          "  --seed n             seed of the perturbations (default 1)\n"
          "  --inject n:fault[:code][@t]  at t s after start (default 0): no_heartbeat, no_sdo,\n"
          "                       silent, emcy, following_error, stuck_fault, clear (repeatable)\n"
          "  --duration s         exit after s seconds (default: run until SIGINT/SIGTERM)\n"
          "  --candump file       log every frame in candump -l format\n"
          "  stdin lines \"<node> <fault> [code]\" inject faults while running.\n");
}

typedef struct {
  int node, fault;
  unsigned code;
  double at;
  int done;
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

int main(int argc, char **argv) {
  const char *bus = NULL, *dump = NULL;
  double duration = INFINITY;
  prs_dsim_config c;
  prs_dsim_config_default(&c);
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
    } else if (!strcmp(a, "--heartbeat")) {
      NEED();
      c.heartbeat_ms = (uint16_t)atoi(v);
    } else if (!strcmp(a, "--coulomb")) {
      NEED();
      c.coulomb = atof(v);
    } else if (!strcmp(a, "--kt-neg")) {
      NEED();
      c.kt_neg = atof(v);
    } else if (!strcmp(a, "--h")) {
      NEED();
      c.h = atof(v);
    } else if (!strcmp(a, "--quantise")) {
      c.quantise = 1;
    } else if (!strcmp(a, "--torque-noise")) {
      NEED();
      c.torque_noise = atof(v);
    } else if (!strcmp(a, "--seed")) {
      NEED();
      c.seed = strtoull(v, NULL, 0);
    } else if (!strcmp(a, "--duration")) {
      NEED();
      duration = atof(v);
    } else if (!strcmp(a, "--candump")) {
      NEED();
      dump = v;
    } else if (!strcmp(a, "--inject")) {
      NEED();
      if (ninj == 32 || parse_inject(v, &inj[ninj])) {
        fprintf(stderr, "prsh-drivesim: --inject %s: expected node:fault[:code][@t] with fault one of no_heartbeat, no_sdo, silent, emcy, following_error, stuck_fault, clear\n", v);
        return 2;
      }
      inj[ninj++].done = 0;
    } else {
      fprintf(stderr, "prsh-drivesim: unknown argument '%s'\n", a);
      usage(stderr);
      return 2;
    }
  }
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
  int fd = prs_socketcan_fd(t), use_stdin = 1, warned = 0;
  char line[256];
  size_t ll = 0;
  while (!stop) {
    double now = prs_can_now(t);
    if (now - t0 >= duration) break;
    for (int k = 0; k < ninj; k++)
      if (!inj[k].done && now - t0 >= inj[k].at) {
        inj[k].done = 1;
        if (prs_dsim_inject(s, inj[k].node, (prs_dsim_fault)inj[k].fault, (uint16_t)inj[k].code, &e)) fprintf(stderr, "prsh-drivesim: %s\n", e.msg);
        else fprintf(stderr, "prsh-drivesim: t = %.3f s: injected fault %d on node %d\n", now - t0, inj[k].fault, inj[k].node);
      }
    prs_dsim_step(s, now);
    double lag = prs_can_now(t) - now;
    if (lag > 0.05 && !warned) {
      warned = 1;
      fprintf(stderr, "prsh-drivesim: warning: one step of the simulation took %.0f ms of wall time: slower than real time on this machine (try --h 0.0005)\n", lag * 1e3);
    }
    double next = prs_dsim_next_event(s, now);
    for (int k = 0; k < ninj; k++)
      if (!inj[k].done && t0 + inj[k].at < next) next = t0 + inj[k].at;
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
