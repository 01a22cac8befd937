/* main.c — prsh: the shell and script runner of the 3PRS machine.
 *
 * main only owns the Lua state; everything else is the prsh_shell library
 * (see prsh.h), so that tests can run the same code in-process. The state is
 * closed on every normal exit, which runs the __gc/__close of open rigs and
 * logs (a drive left enabled by a script is the binding's to disable). */
#include "prs_interrupt.h"
#include "prsh.h"

#include <lauxlib.h>
#include <malloc.h>
#include <stdio.h>

int main(int argc, char **argv) {
  /* Logs of simulations and runs are megabytes, allocated and freed run
   * after run. glibc serves blocks that large with mmap and unmaps them on
   * free, so every run would page-fault its log in again (a quarter of a
   * Fig. 8 simulation's time); keep such blocks in the heap and the heap
   * untrimmed instead. */
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
  lua_State *L = luaL_newstate();
  if (!L) {
    fprintf(stderr, "prsh: cannot create the Lua state: not enough memory\n");
    return PRSH_EXIT_ERROR;
  }
  int rc = prsh_main(L, argc, argv);
  /* an open, enabled rig is stopped and its last run's log written while
   * the log still exists (lua_close would collect it first), as os.exit does */
  if (!prsh_terminating()) {
    prs_interrupt_terminate(PRS_INTERRUPT_CLOSE);
    prs_interrupt_settle();
  }
  lua_close(L); /* __gc of open rigs: drives disabled */
  if (prsh_terminating()) {
    fprintf(stderr, "prsh: terminated by %s\n", prs_interrupt_reason_name(prsh_terminating()));
    prsh_terminate_exit();
  }
  return rc;
}
