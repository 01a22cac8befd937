/* prsh.h — how the parts of the shell talk to each other (internal).
 *
 * cli.c parses the command line and runs chunks; repl.c is the prompt's
 * read-eval-print loop; input.c reads lines (GNU readline on a terminal,
 * plain reads otherwise) and keeps the history; complete.c is Tab;
 * sigint.c turns Ctrl-C into a Lua error and calls prs_interrupt; paths.c
 * finds prsh's Lua library. Everything but main() is in the prsh_shell
 * library so the tests can drive it in-process too. */
#ifndef PRSH_H
#define PRSH_H

#include <lua.h>

#define PRSH_EXIT_OK 0
#define PRSH_EXIT_ERROR 1
#define PRSH_EXIT_USAGE 2

/* cli.c: the whole program on a fresh state; returns the exit status. */
int prsh_main(lua_State *L, int argc, char **argv);
/* Runs the function below its nargs arguments with a traceback handler and
 * Ctrl-C armed; leaves nres results (or the error message) on the stack. */
int prsh_docall(lua_State *L, int nargs, int nres);
/* Prints a failed call's message to stderr ("prsh: " prefix when not at the
 * prompt, a shortened traceback when at it); pops it. Returns status. */
int prsh_report(lua_State *L, int status, int at_prompt);

/* repl.c */
void prsh_repl(lua_State *L);
/* The start-up banner (also -v). */
void prsh_print_version(void);

/* input.c — results of prsh_input_read */
#define PRSH_IN_LINE 1
#define PRSH_IN_EOF 0
#define PRSH_IN_INTR (-1)
void prsh_input_open(lua_State *L, int use_readline);
int prsh_input_read(const char *prompt, char **line); /* *line malloc'd */
void prsh_input_history(const char *line);
void prsh_input_close(void);

/* complete.c: candidates for text ("prs.mo", "m:inv"), a malloc'd
 * NULL-terminated array of malloc'd strings (NULL when none). */
char **prsh_complete_list(lua_State *L, const char *text);
void prsh_complete_install(lua_State *L);

/* sigint.c */
void prsh_sigint_install(lua_State *L); /* once, at start */
void prsh_sigint_arm(int running);      /* 1 while Lua code runs */
int prsh_sigint_fd(void);               /* readable after a Ctrl-C at the prompt */
int prsh_sigint_take(void);             /* 1 if a prompt-time Ctrl-C was pending; clears it */
int prsh_sigint_stopped(void);
/* The terminating signal (SIGTERM, SIGHUP, SIGQUIT) once one came, else 0;
 * the runner and the prompt stop at once when it is set. */
int prsh_terminating(void);
/* After the Lua state is closed: exit by the terminating signal (so the
 * parent sees it), if there was one. */
void prsh_terminate_exit(void);
int prsh_sigcont_take(void);            /* 1 if the process was continued (fg) since the last call */          /* 1 if Ctrl-C stopped code since the last call */

/* paths.c: puts prsh's lua/ first on package.path; returns the directory
 * used, or NULL when none was found. */
const char *prsh_set_paths(lua_State *L, int noenv);

#endif
