/* main.c — prsh: the shell and script runner of the 3PRS machine.
 *
 * main only owns the Lua state; everything else is the prsh_shell library
 * (see prsh.h), so that tests can run the same code in-process. The state is
 * closed on every normal exit, which runs the __gc/__close of open rigs and
 * logs (a drive left enabled by a script is the binding's to disable). */
#include "prsh.h"

#include <lauxlib.h>
#include <stdio.h>

int main(int argc, char **argv) {
  lua_State *L = luaL_newstate();
  if (!L) {
    fprintf(stderr, "prsh: cannot create the Lua state: not enough memory\n");
    return PRSH_EXIT_ERROR;
  }
  int rc = prsh_main(L, argc, argv);
  lua_close(L);
  return rc;
}
