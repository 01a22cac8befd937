/* llog_schema.c — prs.log.schema(): the log schema (src/sim/prs_log_schema.h)
 * as Lua tables, so a script, the manual and a test read the same column
 * names, units and meanings the writers use. */
#include "llog.h"
#include "prs_log_schema.h"

static void push_writers(lua_State *L, unsigned w) {
  static const struct {
    unsigned bit;
    const char *name;
  } ws[] = {{PRS_LOG_W_SIM, "sim"}, {PRS_LOG_W_RIG, "rig"}, {PRS_LOG_W_SAMPLE, "sample"}};
  lua_createtable(L, 3, 0);
  int n = 0;
  for (size_t k = 0; k < sizeof ws / sizeof ws[0]; k++)
    if (w & ws[k].bit) {
      lua_pushstring(L, ws[k].name);
      lua_rawseti(L, -2, ++n);
    }
}

/* "s_%d" -> "s_<i>" as users write it */
static void push_pattern(lua_State *L, const char *pat) {
  luaL_gsub(L, pat, "%d", "<i>");
  luaL_gsub(L, lua_tostring(L, -1), "%s", "<name>");
  lua_remove(L, -2);
}

static int l_schema(lua_State *L) {
  lua_createtable(L, 0, 4);
  lua_pushinteger(L, PRS_LOG_SCHEMA_VERSION);
  lua_setfield(L, -2, "version");
  lua_newtable(L);
  int n = 0;
  for (const prs_log_column_info *c = prs_log_columns; c->name; c++) {
    lua_createtable(L, 0, 4);
    push_pattern(L, c->name);
    lua_setfield(L, -2, "name");
    lua_pushstring(L, c->unit);
    lua_setfield(L, -2, "unit");
    lua_pushstring(L, c->doc);
    lua_setfield(L, -2, "doc");
    push_writers(L, c->writers);
    lua_setfield(L, -2, "writers");
    lua_rawseti(L, -2, ++n);
  }
  lua_setfield(L, -2, "columns");
  lua_newtable(L);
  n = 0;
  for (const prs_log_meta_info *m = prs_log_meta_keys; m->key; m++) {
    lua_createtable(L, 0, 3);
    push_pattern(L, m->key);
    lua_setfield(L, -2, "key");
    lua_pushstring(L, m->doc);
    lua_setfield(L, -2, "doc");
    push_writers(L, m->writers);
    lua_setfield(L, -2, "writers");
    lua_rawseti(L, -2, ++n);
  }
  lua_setfield(L, -2, "meta");
  lua_newtable(L);
  n = 0;
  for (const prs_log_rename *r = prs_log_schema_renames; r->old_name; r++) {
    lua_createtable(L, 0, 3);
    lua_pushstring(L, r->source_prefix ? r->source_prefix : "");
    lua_setfield(L, -2, "source");
    push_pattern(L, r->old_name);
    lua_setfield(L, -2, "old");
    push_pattern(L, r->new_name);
    lua_setfield(L, -2, "new");
    lua_rawseti(L, -2, ++n);
  }
  lua_setfield(L, -2, "renames");
  return 1;
}

const prs_lua_fn prs_lua_log_schema_fns[] = {
    {"schema", l_schema, "prs.log.schema() -> {version, columns = {{name, unit, doc, writers}, ...}, meta = {...}, renames = {...}}",
     "The log schema every writer uses: each column's name (<i> = axis 1..3), unit, meaning and writers (sim, rig, "
     "sample); the metadata keys; and the renames applied when a log written before the schema (no meta.schema) is "
     "loaded. True quantities have short names (pz, s_<i>), what the encoders measure ends in _enc (pz_enc, s_enc_<i>).\n"
     "  for _, c in ipairs(prs.log.schema().columns) do print(c.name, c.unit, c.doc) end"},
    {NULL, NULL, NULL, NULL}};
