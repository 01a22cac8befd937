/* lprogress.c — the one progress line of long work started from the
 * prompt or a script: a simulation, an identification, a calibration
 * design, a rig run, a study point loop.
 *
 * One line on stderr, redrawn in place ("\r ... ESC[K"), at most five
 * times a second, and only when stderr is a terminal and the work has
 * already taken half a second: a quick call at the prompt, a script piped
 * to a file, a test and a doc session print nothing, so no output changes
 * with the speed of the machine. The line is erased when the work ends
 * (or fails, or is interrupted), so what the work prints afterwards starts
 * on a clean line. Updating costs one clock read, and callers update at
 * their own natural beat (a simulation at each position sample): the
 * line never slows the work it reports. PRSH_PROGRESS=0 turns it off. */
#include "prs_lua.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#define SHOW_AFTER 0.5 /* s of work before the line appears */
#define REDRAW 0.2     /* s between redraws */

static double mono(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int wanted(void) {
  const char *e = getenv("PRSH_PROGRESS");
  if (e && !strcmp(e, "0")) return 0;
  return isatty(2);
}

void prs_progress_begin(prs_progress *p, const char *what, double total, const char *unit) {
  memset(p, 0, sizeof *p);
  snprintf(p->what, sizeof p->what, "%s", what ? what : "working");
  snprintf(p->unit, sizeof p->unit, "%s", unit ? unit : "");
  p->total = total;
  p->on = wanted();
  p->t0 = p->last = mono();
}

static void fmt_time(char *b, size_t n, double s) {
  if (!(s >= 0) || s > 1e7) snprintf(b, n, "?");
  else if (s >= 3600) snprintf(b, n, "%dh%02dm", (int)(s / 3600), (int)(s / 60) % 60);
  else if (s >= 60) snprintf(b, n, "%dm%02ds", (int)(s / 60), (int)s % 60);
  else snprintf(b, n, "%.1fs", s);
}

void prs_progress_update(prs_progress *p, double done, const char *extra) {
  if (!p->on) return;
  double now = mono();
  if (now - p->t0 < SHOW_AFTER || now - p->last < REDRAW) return;
  p->last = now;
  double el = now - p->t0;
  char left[32], elapsed[32];
  fmt_time(elapsed, sizeof elapsed, el);
  if (p->total > 0 && done > 0) {
    fmt_time(left, sizeof left, el * (p->total - done) / done);
    fprintf(stderr, "\r%s: %3.0f%% (%.4g of %.4g%s%s), %s elapsed, %s left%s%s\033[K", p->what,
            100 * done / p->total, done, p->total, *p->unit ? " " : "", p->unit, elapsed, left, extra ? ", " : "",
            extra ? extra : "");
  } else {
    fprintf(stderr, "\r%s: %.4g%s%s, %s elapsed%s%s\033[K", p->what, done, *p->unit ? " " : "", p->unit, elapsed,
            extra ? ", " : "", extra ? extra : "");
  }
  fflush(stderr);
  p->drawn = 1;
}

void prs_progress_end(prs_progress *p) {
  if (p->drawn) {
    fputs("\r\033[K", stderr);
    fflush(stderr);
  }
  p->drawn = 0;
  p->on = 0;
}

/* ---- Lua: prs.progress(what, total [, unit]) -> line ------------------- */

#define PROGRESS_MT "prs.progress"

static prs_progress *checkline(lua_State *L) { return luaL_checkudata(L, 1, PROGRESS_MT); }

static int l_new(lua_State *L) {
  const char *what = luaL_checkstring(L, 1);
  double total = luaL_optnumber(L, 2, 0);
  const char *unit = luaL_optstring(L, 3, "");
  prs_progress *p = lua_newuserdatauv(L, sizeof *p, 0);
  prs_progress_begin(p, what, total, unit);
  luaL_setmetatable(L, PROGRESS_MT);
  return 1;
}

static int l_update(lua_State *L) {
  prs_progress *p = checkline(L);
  prs_progress_update(p, luaL_checknumber(L, 2), luaL_optstring(L, 3, NULL));
  return 0;
}

static int l_done(lua_State *L) {
  prs_progress_end(checkline(L));
  return 0;
}

static const prs_lua_fn line_fns[] = {
    {"update", l_update, "line:update(done [, extra])",
     "Redraws the line with done of the total (and a short extra text, e.g. \"3 failed\") when due: at most five times "
     "a second, once the work has taken 0.5 s, only on a terminal."},
    {"done", l_done, "line:done()", "Erases the line (also when the line is garbage collected)."},
    {NULL, NULL, NULL, NULL}};

static const prs_lua_fn progress_fns[] = {
    {"progress", l_new, "prs.progress(what, total [, unit]) -> line",
     "One progress line for long work in a script, as prs.sim, prs.ident and rig runs draw theirs: on stderr, redrawn "
     "in place, with percentage, elapsed and remaining time; silent when stderr is not a terminal, for work under "
     "0.5 s, and with PRSH_PROGRESS=0.\n"
     "  local pr = prs.progress(\"poses\", #poses)\n"
     "  for k, q in ipairs(poses) do measure(q); pr:update(k) end\n"
     "  pr:done()"},
    {NULL, NULL, NULL, NULL}};

void prs_lua_open_progress(lua_State *L, int prs) {
  prs_lua_newclass(L, PROGRESS_MT, "line:", line_fns, (const luaL_Reg[]){{"__gc", l_done}, {"__close", l_done}, {NULL, NULL}});
  prs_lua_register(L, prs, "prs.", progress_fns);
}
