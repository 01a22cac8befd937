/* lintr.c — Ctrl-C as the bindings see it: a cancel check for C loops, and
 * a protected call that a pending stop cannot break.
 *
 * prsh stops a chunk on Ctrl-C by arming a Lua hook (src/shell) and counts
 * the interrupt (prs_interrupt_count). A binding that runs a long C loop
 * (a simulation, a sweep) polls the count through prs_lua_cancel; when it
 * returns with a result that Lua must own (a log), the hook is still armed
 * and would fire inside the very pcall that wraps the result in a userdata,
 * freeing it with the error. prs_lua_pcall_parked parks the hook for that one
 * call: it fires again as soon as the binding returns, and stops the chunk
 * with the result in hand. */
#include "prs_interrupt.h"
#include "prs_lua.h"

void prs_lua_cancel_init(prs_lua_cancel *c) { c->seen = prs_interrupt_count(); }

int prs_lua_cancelled(void *ud) { return prs_interrupt_count() != ((const prs_lua_cancel *)ud)->seen; }

int prs_lua_pcall_parked(lua_State *L, int nargs, int nresults) {
  lua_Hook hook = lua_gethook(L);
  int mask = lua_gethookmask(L), count = lua_gethookcount(L);
  lua_sethook(L, NULL, 0, 0);
  int rc = lua_pcall(L, nargs, nresults, 0);
  lua_sethook(L, hook, mask, count);
  return rc;
}
