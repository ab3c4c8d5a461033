// snowcontact.wong configured from MJCF: an instance whose <config> names its wheels binds itself, so that a
// scene runs in any MuJoCo program once the plugin library is loaded.
//
//   <extension><plugin plugin="snowcontact.wong"><instance name="track">
//     <config key="wheels" value="front_wheel rear_wheel"/> <config key="snow_depth_m" value="0.145"/> ...
//
// The keys and their ranges are `g_keys` below; `snowcontact.multibody.plugin.scene_config` writes them from
// snowcontact's own parameters (their one home). The ground is the scene's own: the world geoms that collide
// (plane, box, mesh, hfield, ...), found by a vertical ray at every sample of the track; the snow lies on it
// at a uniform depth, or up to the top of a geom of the scene's that does not collide (snow_surface_geom:
// a height field of the snow, say), found the same way. The ruts live in the instance's plugin state after
// SW_STATE_SIZE (the track's rut, then the rut each wheel behind the first meets), so mj_resetData clears them
// and mj_copyData copies them. A terrain_file (a CSV of x_m, ground_m and optionally snow_depth_m, one survey line
// as snowcontact's own terrain files) gives the ground under the track, and the snow on it, instead of the geoms.

#include <errno.h>
#include <stdio.h>

#include "wong.h"

#define SW_MAX_RAYS 3600
#define SW_DEGREE (3.14159265358979323846 / 180.0)  // math.radians' factor
#define SW_MAX_TRACK_M 2000.0
#define SW_GROUND_RAY_HEIGHT_M 100.0
#define SW_MAX_POINTS 4000000  // samples or rut nodes of a track: 32 MB per array
#define SW_EDGE_NUDGE_M 1e-7    // far below any feature: the surface a slope of 1 moves by as much

typedef struct {
  const char* name;
  double low, high;  // a number's range; a word's choices are in `words`
  const char* words;
  const char* meaning;
} Key;

// Every key: name, range (or choices), what it is. Ranges bound what is physical, not what is typical.
static const Key g_keys[] = {
    {"wheels", 0, 0, NULL, "1 to 4 body names, front to rear"},
    {"tire", 0, 0, "radial point", "the tyre model"},
    {"contact_force", 0, 0, "normal vertical", "the point tyre's force direction"},
    {"unilateral", 0, 0, "true false", "whether the tyre spring only pushes"},
    {"ray_count", 1, SW_MAX_RAYS, NULL, "rays of the radial tyre"},
    {"ray_half_angle_deg", 1, 180, NULL, "half the radial tyre's arc of rays, deg"},
    {"ray_stiffness_n_per_m", 1, 1e9, NULL, "each ray's spring rate, N/m (of the square-root law, N/m^0.5)"},
    {"ray_law", 0, 0, "square-root linear", "the radial tyre's ray law"},
    {"ray_onset_compression_m", 1e-6, 0.1, NULL, "c0 of the square-root ray law, m"},
    {"tire_radius_m", 0.05, 3, NULL, "unloaded tyre radius, m"},
    {"tire_stiffness_n_per_m", 1e3, 1e9, NULL, "the tyre's vertical stiffness k_u, N/m"},
    {"contact_area_m2", 1e-4, 10, NULL, "the point tyre's contact area A_c, m^2"},
    {"tire_width_m", 0.01, 3, NULL, "tyre width, m"},
    {"snow_depth_m", 0, 10, NULL, "snow depth over the ground, m (or snow_surface_geom, or terrain_file's column)"},
    {"snow_surface_geom", 0, 0, NULL, "a world geom that does not collide whose top is the virgin snow surface"},
    {"terrain_file", 0, 0, NULL,
     "a CSV of the ground along the track, columns x_m, ground_m [, snow_depth_m] (a path, absolute or from the "
     "working directory): the track's ground instead of the scene's geoms"},
    {"snow_density_gcc", 0.01, 0.9, NULL, "the snow's initial density, g/cm^3"},
    {"final_density_gcc", 0.01, 0.917, NULL, "the density the tyre compacts it to, g/cm^3 (ice at most)"},
    {"strength_pa_per_gcc", 1, 1e9, NULL, "the snow's strength P_w per g/cm^3 of density, Pa"},
    {"snow_memory", 0, 0, "plastic elastic", "plastic snow keeps its ruts, elastic snow springs back"},
    {"track_start_m", -SW_MAX_TRACK_M, SW_MAX_TRACK_M, NULL, "where the track begins along x, m"},
    {"track_end_m", -SW_MAX_TRACK_M, SW_MAX_TRACK_M, NULL, "where it ends, m"},
    {"track_y_m", -1e3, 1e3, NULL, "where it runs across, m"},
    {"sample_spacing_m", 1e-4, 0.1, NULL, "spacing of the track's samples, m"},
    {"rut_spacing_m", 1e-4, 0.1, NULL, "spacing of the rut's nodes, m"},
    {"run_in_sinkage_m", 0, 5, NULL, "the front wheel's rut behind x = 0 at the start, m"},
    {"rolling_resistance", 0, 1, NULL, "rolling resistance per newton of load"},
    {"snow_cohesion_pa", 0, 1e7, NULL, "the snow's cohesion c, Pa"},
    {"snow_friction_deg", 0, 89, NULL, "the snow's friction angle, deg"},
    {"bare_friction", 0, 5, NULL, "friction coefficient on bare ground"},
    {"min_ray_incidence", 1e-3, 1, NULL, "smallest incidence of a ray on the surface"},
    {"bulldozing_cohesive_pa", 0, 1e8, NULL,
     "the cohesion term 0.67 c K_pc of the snow's bulldozing resistance, Pa (from snow_cohesion_pa and "
     "snow_friction_deg: snowcontact writes it)"},
    {"bulldozing_weight_per_m", 0, 1e3, NULL,
     "the weight term 0.5 gamma K_pgamma of the snow's bulldozing resistance per P_w, 1/m (from "
     "snow_friction_deg, strength_pa_per_gcc and gravity: snowcontact writes it)"},
    {"drive", 0, 0, "constant-speed torque", "how the vehicle moves along the track"},
    {"travel_joint", 0, 0, NULL, "the slide joint along the track (torque drive)"},
    {"target_speed_mps", 0, 100, NULL, "the speed controller's target, m/s"},
    {"proportional_n_per_mps", 0, 1e9, NULL, "its proportional gain, N per m/s"},
    {"integral_n_per_m", 1e-6, 1e9, NULL, "its integral gain, N/m (the holding force is its integral times it)"},
    {"wheel_force_limit_n", 0, 1e9, NULL, "the largest drive force per wheel, N"},
    {"holding_force_n", -1e9, 1e9, NULL, "the drive force that holds the speed at the start, all wheels, N"},
    {"belly_body", 0, 0, NULL, "the body whose underside drags in the snow (torque drive; none: no belly)"},
    {"belly_offset_m", 0, 0, NULL, "the belly point in that body's frame, 3 numbers, m"},
    {"belly_width_m", 0, 10, NULL, "the belly's width, m"},
    {"belly_area_m2", 0, 100, NULL, "the belly's area that rests on the snow, m^2"},
    {"belly_max_pressure_per_strength", 0, 100, NULL, "the highest snow pressure under the belly, per P_w"},
    {"trailing_coefficients", 0, 1, NULL,
     "plastic snow: each wheel's resistance in the rut of the wheels ahead, per newton of load and of depth ratio"},
    {"trailing_depth_scale_m", 1e-3, 10, NULL, "plastic snow: the depth of the trailing resistance's ratio, m"},
};

#define KEY_COUNT ((int)(sizeof(g_keys) / sizeof(g_keys[0])))

int sw_config_names(const char** names, int room) {
  for (int i = 0; i < KEY_COUNT && i < room; i++) names[i] = g_keys[i].name;
  return KEY_COUNT;
}

// ---------------------------------------------------------------------------------------------------------
// Reading the config: every problem is one line naming the instance, the key, its value and what is valid.

typedef struct {
  const mjModel* m;
  int instance;
  char* error;
  int error_size;
} Reader;

static const Key* key_named(const char* name) {
  for (int i = 0; i < KEY_COUNT; i++) {
    if (!strcmp(g_keys[i].name, name)) return &g_keys[i];
  }
  return NULL;
}

static const char* text(const Reader* r, const char* name) {
  const char* value = mj_getPluginConfig(r->m, r->instance, name);
  return value ? value : "";
}

const char* sw_instance_name(const mjModel* m, int instance) {
  const char* name = m->names + m->name_pluginadr[instance];
  return name[0] ? name : "(unnamed)";
}

static int fail(const Reader* r, const char* name, const char* value, const char* expected) {
  const char* quote = value[0] ? "'" : "";
  snprintf(r->error, r->error_size, "snowcontact.wong instance '%s': config key '%s' is %s%s%s: expected %s",
           sw_instance_name(r->m, r->instance), name, quote, value[0] ? value : "missing", quote, expected);
  return -1;
}

// A number in the key's range; `fallback` where it is not given (NAN: the key is required).
static int number(const Reader* r, const char* name, double fallback, double* out) {
  const Key* key = key_named(name);
  const char* value = text(r, name);
  char expected[300];
  snprintf(expected, sizeof(expected), "a number in [%g, %g] (%s)", key->low, key->high, key->meaning);
  if (!value[0]) {
    if (isnan(fallback)) return fail(r, name, value, expected);
    *out = fallback;
    return 0;
  }
  char* end;
  errno = 0;
  double parsed = strtod(value, &end);
  int converted = end != value;  // blanks alone convert nothing: not a number, nor the fallback
  while (*end == ' ') end++;
  if (!converted || *end || errno || !(parsed >= key->low && parsed <= key->high)) {
    return fail(r, name, value, expected);
  }
  *out = parsed;
  return 0;
}

// Exactly `count` numbers, each in the key's range where it has one (low < high).
static int numbers(const Reader* r, const char* name, int count, const char* expected, double* out) {
  const Key* key = key_named(name);
  const char* value = text(r, name);
  char* end = (char*)value;
  for (int k = 0; k < count; k++) {
    char* start = end;
    out[k] = strtod(start, &end);
    if (end == start || !isfinite(out[k]) || (key->low < key->high && !(out[k] >= key->low && out[k] <= key->high))) {
      return fail(r, name, value, expected);
    }
  }
  while (*end == ' ') end++;
  return *end ? fail(r, name, value, expected) : 0;
}

// The index of the key's value among its words; `fallback` where it is not given (-1: the key is required).
static int word(const Reader* r, const char* name, int fallback, int* out) {
  const Key* key = key_named(name);
  const char* value = text(r, name);
  char expected[300];
  snprintf(expected, sizeof(expected), "one of: %s (%s)", key->words, key->meaning);
  if (!value[0]) {
    if (fallback < 0) return fail(r, name, value, expected);
    *out = fallback;
    return 0;
  }
  size_t length = strlen(value);
  int index = 0;
  for (const char* w = key->words; *w; index++) {
    size_t n = strcspn(w, " ");
    if (n == length && !strncmp(w, value, n)) {
      *out = index;
      return 0;
    }
    w += n;
    while (*w == ' ') w++;
  }
  return fail(r, name, value, expected);
}

// A body or joint named by the key's value, or -1 where it is empty and `optional`.
static int object(const Reader* r, const char* name, const char* value, int type, int optional, int* out) {
  if (!value[0] && optional) {
    *out = -1;
    return 0;
  }
  *out = mj_name2id(r->m, type, value);
  if (*out < 0) {
    const Key* key = key_named(name);
    char expected[300];
    snprintf(expected, sizeof(expected), "the name of a %s in the model (%s)", type == mjOBJ_BODY ? "body" : "joint",
             key->meaning);
    return fail(r, name, value, expected);
  }
  return 0;
}

// The wheels' body names, at most SW_MAX_WHEELS; their ids where `ids` is given.
static int wheel_names(const Reader* r, int* count, int* ids) {
  const char* value = text(r, "wheels");
  char expected[120];
  snprintf(expected, sizeof(expected), "1 to %d body names, front to rear", SW_MAX_WHEELS);
  *count = 0;
  for (const char* w = value; *w;) {
    while (*w == ' ') w++;
    size_t n = strcspn(w, " ");
    if (!n) break;
    if (*count == SW_MAX_WHEELS || n >= 200) return fail(r, "wheels", value, expected);
    if (ids) {
      char body[200];
      memcpy(body, w, n);
      body[n] = 0;
      if (object(r, "wheels", body, mjOBJ_BODY, 0, &ids[*count])) return -1;
      for (int k = 0; k < *count; k++) {
        if (ids[k] == ids[*count]) return fail(r, "wheels", value, "distinct body names, each wheel once");
      }
    }
    (*count)++;
    w += n;
  }
  return *count ? 0 : fail(r, "wheels", value, expected);
}

static void trailing_expected(char* expected, size_t size, int wheels) {
  snprintf(expected, size, "%d number%s in [0, 1], one per wheel, front to rear", wheels, wheels == 1 ? "" : "s");
}

// Every key given is checked, also one the instance's tyre, drive or snow leaves unused (a typo among the torque
// drive's keys is found under constant speed too): numbers against their ranges, words against their choices,
// names against the model's bodies and joints, lists by their length.
static int check_given(const Reader* r, int wheels) {
  for (int i = 0; i < KEY_COUNT; i++) {
    const Key* key = &g_keys[i];
    const char* value = text(r, key->name);
    double numbers_read[SW_MAX_WHEELS > 3 ? SW_MAX_WHEELS : 3];
    int index;
    if (!value[0] || !strcmp(key->name, "wheels")) continue;
    if (key->words) {
      if (word(r, key->name, 0, &index)) return -1;
    } else if (!strcmp(key->name, "travel_joint")) {
      if (object(r, key->name, value, mjOBJ_JOINT, 0, &index)) return -1;
    } else if (!strcmp(key->name, "belly_body")) {
      if (object(r, key->name, value, mjOBJ_BODY, 0, &index)) return -1;
    } else if (!strcmp(key->name, "belly_offset_m")) {
      if (numbers(r, key->name, 3, "3 numbers, m", numbers_read)) return -1;
    } else if (!strcmp(key->name, "trailing_coefficients")) {
      char expected[200];
      trailing_expected(expected, sizeof(expected), wheels);
      if (numbers(r, key->name, wheels, expected, numbers_read)) return -1;
    } else if (key->low < key->high) {
      if (number(r, key->name, 0.0, numbers_read)) return -1;
      if (!strcmp(key->name, "ray_count") && numbers_read[0] != floor(numbers_read[0])) {
        return fail(r, key->name, value, "a whole number of rays");
      }
    }
  }
  return 0;
}

static int configured(const mjModel* m, int instance) {
  const char* wheels = mj_getPluginConfig(m, instance, "wheels");
  return wheels && wheels[0];
}

// A wheel of this instance that another configured instance names too would meet the snow twice: refused.
static int wheels_shared(const Reader* r, const int* ids, int count) {
  const mjModel* m = r->m;
  for (int i = 0; i < m->nplugin; i++) {
    int others[SW_MAX_WHEELS], other_count;
    Reader other = {m, i, r->error, r->error_size};
    if (i == r->instance || m->plugin[i] != m->plugin[r->instance] || !configured(m, i) ||
        wheel_names(&other, &other_count, others)) {
      continue;  // another plugin's, or an instance whose own error its own init reports
    }
    for (int w = 0; w < count; w++) {
      for (int k = 0; k < other_count; k++) {
        if (ids[w] != others[k]) continue;
        char expected[300];
        snprintf(expected, sizeof(expected),
                 "wheels that no other instance names ('%s' is a wheel of instance '%s' too)",
                 m->names + m->name_bodyadr[ids[w]], sw_instance_name(m, i));
        return fail(r, "wheels", text(r, "wheels"), expected);
      }
    }
  }
  return 0;
}

// What sizes the instance: its samples, ray count, wheels and rut nodes.
typedef struct {
  int wheels, radial, plastic, rays;
  double start, end, spacing, rut_spacing;
  int64_t samples, rut_nodes;
} Shape;

static int shape(const Reader* r, Shape* s) {
  int tire, memory;
  if (wheel_names(r, &s->wheels, NULL) || word(r, "tire", -1, &tire) || word(r, "snow_memory", -1, &memory)) {
    return -1;
  }
  s->radial = tire == 0;
  s->plastic = memory == 0;
  double rays = 1.0;
  if (s->radial && number(r, "ray_count", NAN, &rays)) return -1;
  if (rays != floor(rays)) return fail(r, "ray_count", text(r, "ray_count"), "a whole number of rays");
  s->rays = (int)rays;
  if (number(r, "track_start_m", NAN, &s->start) || number(r, "track_end_m", NAN, &s->end) ||
      number(r, "sample_spacing_m", NAN, &s->spacing) || number(r, "rut_spacing_m", 0.002, &s->rut_spacing)) {
    return -1;
  }
  if (!(s->end > s->start)) return fail(r, "track_end_m", text(r, "track_end_m"), "a number above track_start_m");
  s->samples = (int64_t)ceil((s->end - s->start) / s->spacing) + 1;
  s->rut_nodes = s->plastic ? (int64_t)ceil((s->end - s->start) / s->rut_spacing) + 1 : 0;
  char most[120];
  snprintf(most, sizeof(most), "a spacing that gives at most %d points over the track", SW_MAX_POINTS);
  if (s->samples > SW_MAX_POINTS) return fail(r, "sample_spacing_m", text(r, "sample_spacing_m"), most);
  if (s->rut_nodes > SW_MAX_POINTS) return fail(r, "rut_spacing_m", text(r, "rut_spacing_m"), most);
  if (s->plastic && s->rut_nodes < 2) s->rut_nodes = 2;
  return 0;
}

int sw_state_size(const mjModel* m, int instance, char* error, int error_size) {
  if (!configured(m, instance)) return SW_STATE_SIZE;
  Reader r = {m, instance, error, error_size};
  Shape s;
  if (shape(&r, &s)) return -1;
  return (int)(SW_STATE_SIZE + s.rut_nodes * s.wheels);
}

// The joints from the world to a body, world first: (dof, joint, type) of each slide or hinge.
static int wheel_chain(const Reader* r, SwBinding* b, int wheel, int body) {
  const mjModel* m = r->m;
  int length = 0;
  int64_t dof[SW_MAX_CHAIN], joint[SW_MAX_CHAIN], type[SW_MAX_CHAIN];
  for (int at = body; at > 0; at = m->body_parentid[at]) {
    for (int j = m->body_jntadr[at] + m->body_jntnum[at] - 1; j >= m->body_jntadr[at]; j--) {
      int kind = m->jnt_type[j];
      if (kind != mjJNT_SLIDE && kind != mjJNT_HINGE) {
        return fail(r, "wheels", m->names + m->name_bodyadr[body], "wheels whose joints are slides and hinges");
      }
      if (length == SW_MAX_CHAIN) {
        return fail(r, "wheels", m->names + m->name_bodyadr[body], "wheels at most 8 joints from the world");
      }
      dof[length] = m->jnt_dofadr[j];
      joint[length] = j;
      type[length] = kind;
      length++;
    }
  }
  b->chain_length[wheel] = length;
  for (int k = 0; k < length; k++) {
    b->chain_dof[wheel][k] = dof[length - 1 - k];
    b->chain_joint[wheel][k] = joint[length - 1 - k];
    b->chain_type[wheel][k] = type[length - 1 - k];
  }
  return 0;
}

// The snow's top: snow_depth_m over the ground, or a geom's (snow_surface_geom); exactly one of them.
static int snow_surface(const Reader* r, SwInstance* self, double* depth) {
  const mjModel* m = r->m;
  const char* geom = text(r, "snow_surface_geom");
  self->snow_geom = -1;
  if (!geom[0]) return number(r, "snow_depth_m", NAN, depth);
  if (text(r, "snow_depth_m")[0]) {
    return fail(r, "snow_depth_m", text(r, "snow_depth_m"), "no depth where snow_surface_geom gives the snow's top");
  }
  int g = mj_name2id(m, mjOBJ_GEOM, geom);
  if (g < 0 || m->geom_bodyid[g] != 0 || m->geom_contype[g] || m->geom_conaffinity[g]) {
    return fail(r, "snow_surface_geom", geom,
                "the name of a world geom that does not collide (contype=\"0\" conaffinity=\"0\": the snow is "
                "the plugin's, not MuJoCo's contact)");
  }
  self->snow_geom = g;
  *depth = 0.0;
  return 0;
}

// A CSV line's cells, split at commas in place, each without its surrounding blanks; their count.
static int cells(char* line, char** out, int room) {
  int count = 0;
  for (char* cell = line; count < room;) {
    char* comma = strchr(cell, ',');
    if (comma) *comma = 0;
    while (*cell == ' ' || *cell == '\t') cell++;
    char* end = cell + strlen(cell);
    while (end > cell && strchr(" \t\r\n", end[-1])) *--end = 0;
    out[count++] = cell;
    if (!comma) break;
    cell = comma + 1;
  }
  return count;
}

// Whether fgets read a whole line (its end, or the file's), not the start of a longer one.
static int whole_line(const char* line, FILE* file) { return strchr(line, '\n') || feof(file); }

// terrain_file: its rows into self->terrain (x, ground, depth each, terrain_points of them), or one line saying what
// is wrong with it, naming the file, the line and the column.
static int read_terrain(const Reader* r, SwInstance* self, const char* path) {
  static const char* names[3] = {"x_m", "ground_m", "snow_depth_m"};
  char expected[700];
  FILE* file = fopen(path, "r");
  if (!file) {
    snprintf(expected, sizeof(expected), "a readable CSV file (%s)", strerror(errno));
    return fail(r, "terrain_file", path, expected);
  }
  char line[4096] = "";
  char* cell[8];
  int column[3] = {-1, -1, -1}, columns = 0, bad = 0;
  errno = 0;
  if (!fgets(line, sizeof(line), file) && ferror(file)) {  // a directory, say
    snprintf(expected, sizeof(expected), "a readable CSV file (%s)", strerror(errno));
    fclose(file);
    return fail(r, "terrain_file", path, expected);
  }
  if (!whole_line(line, file)) {
    fclose(file);
    return fail(r, "terrain_file", path, "a header line of at most 4095 characters");
  }
  if (line[0]) {
    char* header = strncmp(line, "\xef\xbb\xbf", 3) ? line : line + 3;  // spreadsheets write a BOM
    columns = cells(header, cell, 8);
    for (int c = 0; c < columns && !bad; c++) {
      int known = -1;
      for (int k = 0; k < 3; k++) {
        if (!strcmp(cell[c], names[k])) known = k;
      }
      if (known < 0 || column[known] >= 0) bad = 1;
      else column[known] = c;
    }
  }
  if (bad || column[0] < 0 || column[1] < 0) {
    fclose(file);
    return fail(r, "terrain_file", path, "a CSV whose header names x_m, ground_m and optionally snow_depth_m, each once");
  }
  int64_t room = 0, count = 0;
  double* rows = NULL;
  for (int number = 2; fgets(line, sizeof(line), file); number++) {
    char* first = line;
    while (*first == ' ' || *first == '\t') first++;
    if (!*first || *first == '\n' || *first == '\r') continue;  // an empty line
    const char* problem = NULL;
    if (!whole_line(line, file)) problem = "a line of at most 4095 characters";
    else if (cells(line, cell, 8) != columns) problem = "a row of as many cells as the header";
    double value[3] = {0.0, 0.0, 0.0};
    for (int k = 0; k < 3 && !problem; k++) {
      if (column[k] < 0) continue;
      char* end;
      errno = 0;
      value[k] = strtod(cell[column[k]], &end);
      if (end == cell[column[k]] || *end || errno || !isfinite(value[k])) {
        snprintf(expected, sizeof(expected), "a number in column %s", names[k]);
        problem = expected;
      }
    }
    if (!problem && count > 0 && !(value[0] > rows[3 * (count - 1)])) problem = "x_m increasing from row to row";
    if (!problem && !(value[2] >= 0.0 && value[2] <= 10.0)) {
      problem = "a snow_depth_m from 0 to 10 m (the key's range)";
    }
    if (problem) {
      fclose(file);
      free(rows);
      char where[600];
      snprintf(where, sizeof(where), "%s:%d", path, number);
      return fail(r, "terrain_file", where, problem);
    }
    if (count == room) {
      room = room ? 2 * room : 256;
      double* grown = (double*)realloc(rows, sizeof(double) * 3 * (size_t)room);
      if (!grown) {
        fclose(file);
        free(rows);
        return fail(r, "terrain_file", path, "a file that fits in memory");
      }
      rows = grown;
    }
    memcpy(rows + 3 * count, value, sizeof(value));
    count++;
  }
  fclose(file);
  if (count < 2) {
    free(rows);
    return fail(r, "terrain_file", path, "a CSV of at least 2 rows under its header");
  }
  self->terrain = rows;  // row after row: x, ground, depth
  self->terrain_points = count;
  self->terrain_depth = column[2] >= 0;
  return 0;
}

// np.interp of the terrain file's column c at x: linear between its rows, held beyond them.
static double terrain_at(const SwInstance* self, int c, double x) {
  const double* row = self->terrain;  // row k: x at row[3 k], column c at row[3 k + c]
  int64_t n = self->terrain_points;
  if (!(x > row[0])) return row[c];
  if (!(x < row[3 * (n - 1)])) return row[3 * (n - 1) + c];
  int64_t low = 0, high = n - 1;  // x of row low < x < x of row high
  while (high - low > 1) {
    int64_t middle = (low + high) / 2;
    if (row[3 * middle] <= x) low = middle;
    else high = middle;
  }
  const double* a = row + 3 * low;
  const double* b = a + 3;
  double slope = (b[c] - a[c]) / (b[0] - a[0]);
  return slope * (x - a[0]) + a[c];
}

// The run-in rut the front wheel left behind x = 0 is no deeper than the snow there compacts: its z_w.
static int run_in_fits(const Reader* r, const SwInstance* self, double max_sinkage) {
  // With slack for the 12 digits a scene writes its numbers with: a light snow's static sinkage is its z_w.
  if (!(self->run_in_sinkage > max_sinkage * (1.0 + 1e-9))) return 0;
  char expected[200];
  snprintf(expected, sizeof(expected), "at most the snow's z_w at x = 0, %.12g m: a rut no deeper than it compacts",
           max_sinkage);
  return fail(r, "run_in_sinkage_m", text(r, "run_in_sinkage_m"), expected);
}

// The snow's z_w (snow.wong_max_sinkage_m) of a depth.
static double max_sinkage_of(const SwInstance* self, double depth) {
  return depth * (1.0 - self->density / (depth > 0 ? self->final_density : 1.0));
}

static double* take(double** cursor, int64_t count) {
  double* start = *cursor;
  *cursor += count;
  return start;
}

int sw_configure(const mjModel* m, mjtNum* state, int instance, SwInstance* self, char* error, int error_size) {
  if (!configured(m, instance)) return 0;
  Reader r = {m, instance, error, error_size};
  SwBinding* b = &self->binding;
  Shape s;
  int ids[SW_MAX_WHEELS], force, unilateral, drive, wheels;
  double depth, density, final_density, strength_per_gcc, friction_deg;
  if (shape(&r, &s) || wheel_names(&r, &wheels, ids) || wheels_shared(&r, ids, wheels) || check_given(&r, wheels)) {
    return -1;
  }
  if (word(&r, "contact_force", 0, &force) || word(&r, "unilateral", 0, &unilateral) ||
      word(&r, "drive", 0, &drive)) {
    return -1;
  }
  if (number(&r, "tire_radius_m", NAN, &b->radius) ||
      number(&r, "tire_stiffness_n_per_m", NAN, &b->tire_stiffness) ||
      number(&r, "contact_area_m2", NAN, &b->contact_area) || number(&r, "tire_width_m", NAN, &b->tire_width) ||
      number(&r, "snow_density_gcc", NAN, &density) ||
      number(&r, "final_density_gcc", NAN, &final_density) ||
      number(&r, "strength_pa_per_gcc", NAN, &strength_per_gcc) || number(&r, "track_y_m", 0.0, &self->track_y) ||
      number(&r, "run_in_sinkage_m", 0.0, &self->run_in_sinkage) ||
      number(&r, "rolling_resistance", NAN, &b->rolling_coefficient) ||
      number(&r, "snow_cohesion_pa", NAN, &b->cohesion_pa) || number(&r, "snow_friction_deg", NAN, &friction_deg) ||
      number(&r, "bare_friction", NAN, &b->bare_friction) ||
      number(&r, "min_ray_incidence", NAN, &b->min_incidence) ||
      number(&r, "bulldozing_cohesive_pa", NAN, &b->bulldozing_cohesive_pa) ||
      number(&r, "bulldozing_weight_per_m", NAN, &b->bulldozing_weight_per_m)) {
    return -1;
  }
  const char* terrain_file = text(&r, "terrain_file");
  if (terrain_file[0] && read_terrain(&r, self, terrain_file)) return -1;
  if (self->terrain_depth) {  // the file gives the snow
    self->snow_geom = -1;
    depth = 0.0;
    const char* why = "none where terrain_file has a snow_depth_m column";
    if (text(&r, "snow_depth_m")[0]) return fail(&r, "snow_depth_m", text(&r, "snow_depth_m"), why);
    if (text(&r, "snow_surface_geom")[0]) return fail(&r, "snow_surface_geom", text(&r, "snow_surface_geom"), why);
  } else if (snow_surface(&r, self, &depth)) {
    return -1;
  }
  if ((depth > 0 || self->snow_geom >= 0 || self->terrain_depth) && !(final_density > density)) {
    return fail(&r, "final_density_gcc", text(&r, "final_density_gcc"), "a density above snow_density_gcc");
  }
  self->density = density;
  self->final_density = final_density;
  // The snow's depth along the track is known here unless a geom or the file gives it (then: at sampling).
  if (s.plastic && !self->terrain_depth && self->snow_geom < 0 && run_in_fits(&r, self, max_sinkage_of(self, depth))) {
    return -1;
  }
  double half_angle_deg = 90.0, ray_stiffness = b->tire_stiffness, onset = 0.0;
  int ray_law = 1;  // the point tyre's one ray is linear
  if (s.radial && (number(&r, "ray_half_angle_deg", NAN, &half_angle_deg) ||
                   number(&r, "ray_stiffness_n_per_m", NAN, &ray_stiffness) || word(&r, "ray_law", -1, &ray_law) ||
                   (ray_law == 0 && number(&r, "ray_onset_compression_m", NAN, &onset)))) {
    return -1;
  }
  b->wheels = wheels;
  for (int w = 0; w < wheels; w++) {
    b->wheel_body[w] = ids[w];
    if (wheel_chain(&r, b, w, ids[w])) return -1;
  }
  b->radial = s.radial;
  b->linear_stages = 1;
  b->square_root_rays = ray_law == 0;
  b->ray_onset_compression = onset;
  b->normal_force = force == 0;
  b->unilateral = unilateral == 0;
  b->torque_drive = drive == 1;
  b->rays = s.rays;
  b->tan_friction = tan(friction_deg * SW_DEGREE);
  b->belly_body = -1;
  if (b->torque_drive) {
    int travel, belly;
    const char* travel_name = text(&r, "travel_joint");
    if (object(&r, "travel_joint", travel_name[0] ? travel_name : "travel", mjOBJ_JOINT, 0, &travel) ||
        number(&r, "target_speed_mps", NAN, &b->target_mps) ||
        number(&r, "proportional_n_per_mps", NAN, &b->proportional) ||
        number(&r, "integral_n_per_m", NAN, &b->integral_gain) ||
        number(&r, "wheel_force_limit_n", NAN, &b->force_limit_n) ||
        number(&r, "holding_force_n", 0.0, &self->holding_force) ||
        object(&r, "belly_body", text(&r, "belly_body"), mjOBJ_BODY, 1, &belly)) {
      return -1;
    }
    b->travel_dof = m->jnt_dofadr[travel];
    b->all_wheels = 0;  // every configured instance's wheels: the controller's command is per wheel
    for (int i = 0; i < m->nplugin; i++) {
      int count;
      Reader other = {m, i, error, error_size};
      if (m->plugin[i] == m->plugin[instance] && configured(m, i) && !wheel_names(&other, &count, NULL)) {
        b->all_wheels += count;
      }
    }
    if (belly >= 0) {
      if (numbers(&r, "belly_offset_m", 3, "3 numbers, m", b->belly_offset)) return -1;
      if (number(&r, "belly_width_m", NAN, &b->belly_width) || number(&r, "belly_area_m2", NAN, &b->belly_area) ||
          number(&r, "belly_max_pressure_per_strength", NAN, &b->belly_max_pressure_per_strength)) {
        return -1;
      }
      b->belly_body = belly;
    }
  }

  // The arrays: the track's samples (8 x samples) and block tops, the rays (4 x rays), scratch and outputs.
  int64_t n = s.samples, rays = s.rays, blocks = n / SW_SURFACE_BLOCK + 1;
  int64_t total =
      8 * n + blocks + 4 * rays + SW_SCRATCH_PER_RAY * rays + SW_OUTPUTS * wheels + 2 * wheels * rays + s.rut_nodes;
  self->owned = (double*)calloc((size_t)total, sizeof(double));
  if (!self->owned) return fail(&r, "track_end_m", text(&r, "track_end_m"), "a track that fits in memory");
  double* cursor = self->owned;
  b->samples = n;
  b->surface_x = take(&cursor, n);
  b->surface_z = take(&cursor, n);
  b->surface_slope = take(&cursor, n);
  b->strength = take(&cursor, n);
  b->max_sinkage = take(&cursor, n);
  b->kappa = take(&cursor, n);
  b->log_kappa_max_sinkage = take(&cursor, n);
  b->snow_top = take(&cursor, n);
  b->block_top = take(&cursor, blocks);
  double* ray_sin = take(&cursor, rays);
  double* ray_cos = take(&cursor, rays);
  double* ray_stiffness_each = take(&cursor, rays);
  double* ray_area = take(&cursor, rays);
  b->scratch = take(&cursor, SW_SCRATCH_PER_RAY * rays);
  b->output = take(&cursor, SW_OUTPUTS * wheels + 2 * wheels * rays);
  // tire.radial_tire's rays: the centres of equal sectors, each column the ground under its arc element.
  double half_angle = half_angle_deg * SW_DEGREE, sector = 2.0 * half_angle / (double)rays;
  for (int64_t i = 0; i < rays; i++) {
    double angle = s.radial ? -half_angle + sector * ((double)i + 0.5) : 0.0;
    ray_sin[i] = sin(angle);
    ray_cos[i] = cos(angle);
    ray_stiffness_each[i] = s.radial ? ray_stiffness : b->tire_stiffness;
    ray_area[i] = s.radial ? b->tire_width * b->radius * sector * ray_cos[i] : b->contact_area;
  }
  b->ray_sin = ray_sin;
  b->ray_cos = ray_cos;
  b->ray_stiffness = ray_stiffness_each;
  b->ray_area = ray_area;

  for (int64_t k = 0; k < n; k++) ((double*)b->surface_x)[k] = s.start + s.spacing * (double)k;
  self->snow_depth = depth;
  self->strength_per_gcc = strength_per_gcc;
  self->ground_top = SW_GROUND_RAY_HEIGHT_M;

  // The ruts, in plugin state: the track's, then what each wheel behind the first meets (the first meets the
  // virgin snow: its met rut is never pressed).
  if (s.plastic) {
    mjtNum* ruts = state + SW_STATE_SIZE;
    b->rut_nodes = s.rut_nodes;
    b->rut_first = 0;
    b->rut_start = s.start;
    b->rut_spacing = s.rut_spacing;
    b->rut = ruts;
    b->met_rut[0] = take(&cursor, s.rut_nodes);  // zeros, never pressed
    for (int w = 1; w < wheels; w++) b->met_rut[w] = ruts + w * s.rut_nodes;
    char expected[200];
    trailing_expected(expected, sizeof(expected), wheels);
    if (numbers(&r, "trailing_coefficients", wheels, expected, b->trailing_coefficient) ||
        number(&r, "trailing_depth_scale_m", NAN, &b->trailing_depth_scale)) {
      return -1;
    }
    b->final_strength = strength_per_gcc * final_density;
  }
  b->commits = 1;
  self->instance = instance;
  self->configured = 1;
  self->model = m;
  self->state_size = m->plugin_statenum[instance];
  return 0;
}

void sw_block_tops(const double* surface, int64_t samples, double* tops) {
  for (int64_t start = 0; start < samples; start += SW_SURFACE_BLOCK) {
    double top = surface[start];
    for (int64_t k = start + 1; k < samples && k < start + SW_SURFACE_BLOCK; k++) {
      if (surface[k] > top) top = surface[k];
    }
    tops[start / SW_SURFACE_BLOCK] = top;
  }
}

// How far a ray straight down from `start` runs to geom g, or -1 if it misses. A ray along an edge between two
// of a mesh's or height field's triangles can slip between them (and find a face below): it is cast again
// SW_EDGE_NUDGE_M to either side across the track, and the nearest hit counts.
static double drop_onto(const mjModel* m, const mjData* d, int g, const mjtNum start[3]) {
  const mjtNum down[3] = {0.0, 0.0, -1.0};
  int type = m->geom_type[g];
  if (type == mjGEOM_MESH || type == mjGEOM_HFIELD) {
    double nearest = -1.0;
    for (int nudge = -1; nudge <= 1; nudge++) {
      const mjtNum from[3] = {start[0], start[1] + nudge * SW_EDGE_NUDGE_M, start[2]};
      double distance =
          type == mjGEOM_MESH ? mj_rayMesh(m, d, g, from, down, NULL) : mj_rayHfield(m, d, g, from, down, NULL);
      if (distance >= 0 && (nearest < 0 || distance < nearest)) nearest = distance;
    }
    return nearest;
  }
  return mju_rayGeom(d->geom_xpos + 3 * g, d->geom_xmat + 9 * g, m->geom_size + 3 * g, start, down, m->geom_type[g],
                     NULL);
}

// The highest ground under (x, y): the nearest hit of a ray straight down on the world's colliding geoms.
static int ground_height(const mjModel* m, const mjData* d, double top, double x, double y, double* z) {
  const mjtNum start[3] = {x, y, top};
  double nearest = -1.0;
  for (int g = 0; g < m->ngeom; g++) {
    if (m->geom_bodyid[g] != 0 || !(m->geom_contype[g] || m->geom_conaffinity[g])) continue;
    double distance = drop_onto(m, d, g, start);
    if (distance >= 0 && (nearest < 0 || distance < nearest)) nearest = distance;
  }
  if (nearest < 0) return -1;
  *z = top - nearest;
  return 0;
}

int sw_sample_track(const mjModel* m, const mjData* d, SwInstance* self, char* error, int error_size) {
  SwBinding* b = &self->binding;
  int64_t n = b->samples;
  double* z = (double*)b->surface_z;
  double* top = (double*)b->snow_top;
  double* slope = (double*)b->surface_slope;
  int snowy = 0;
  for (int64_t k = 0; k < n; k++) {
    double ground;
    if (self->terrain_points > 0) {
      ground = terrain_at(self, 1, b->surface_x[k]);
    } else if (ground_height(m, d, self->ground_top, b->surface_x[k], self->track_y, &ground)) {
      snprintf(error, error_size,
               "snowcontact.wong instance '%s': no colliding world geom under its track at x = %g m, y = %g m "
               "(below %g m): give the scene a ground there or set track_start_m, track_end_m, track_y_m",
               sw_instance_name(m, self->instance), b->surface_x[k], self->track_y, self->ground_top);
      return -1;
    }
    double depth = self->terrain_depth ? terrain_at(self, 2, b->surface_x[k]) : self->snow_depth;
    if (self->snow_geom >= 0) {  // up to the snow geom's top where it is above the ground, else bare
      const mjtNum start[3] = {b->surface_x[k], self->track_y, self->ground_top};
      double distance = drop_onto(m, d, self->snow_geom, start);
      depth = distance >= 0 ? self->ground_top - distance - ground : 0.0;
      if (!(depth > 0.0)) depth = 0.0;
      if (depth > 0.0) snowy = 1;
    }
    z[k] = ground + depth;  // the virgin snow surface
    top[k] = z[k];
    // The snow's constants (snow.wong_max_sinkage_m, params.snow_strength_pa, snow.wong_kappa_per_m).
    double max_sinkage = max_sinkage_of(self, depth);
    double strength = self->strength_per_gcc * self->density;
    double kappa = max_sinkage > 0 ? b->tire_stiffness / (b->contact_area * strength) : 1.0;
    ((double*)b->strength)[k] = strength;
    ((double*)b->max_sinkage)[k] = max_sinkage;
    ((double*)b->kappa)[k] = kappa;
    ((double*)b->log_kappa_max_sinkage)[k] = max_sinkage > 0 ? log(kappa * max_sinkage) : 0.0;
  }
  if (self->snow_geom >= 0 && !snowy) {
    snprintf(error, error_size,
             "snowcontact.wong instance '%s': its snow_surface_geom '%s' is above the ground nowhere along its "
             "track (y = %g m): place it over the track or give snow_depth_m",
             sw_instance_name(m, self->instance), m->names + m->name_geomadr[self->snow_geom],
             self->track_y);
    return -1;
  }
  // np.gradient on a uniform grid: central differences inside, one-sided at the ends.
  double h = b->surface_x[1] - b->surface_x[0];
  if (b->rut_nodes > 0 && b->surface_x[0] < 0.0) {  // the run-in rut lies behind x = 0 (sw_start)
    int64_t k = (int64_t)floor((0.0 - b->surface_x[0]) / h);
    k = k > n - 2 ? n - 2 : k;
    double fraction = (0.0 - b->surface_x[k]) / h, low = b->max_sinkage[k], high = b->max_sinkage[k + 1];
    Reader r = {m, self->instance, error, error_size};
    if (run_in_fits(&r, self, low + (fraction > 1.0 ? 1.0 : fraction) * (high - low))) return -1;
  }
  for (int64_t k = 1; k < n - 1; k++) slope[k] = (z[k + 1] - z[k - 1]) / (2.0 * h);
  slope[0] = (z[1] - z[0]) / h;
  slope[n - 1] = (z[n - 1] - z[n - 2]) / h;
  sw_block_tops(z, n, (double*)b->block_top);
  self->sampled = 1;
  return 0;
}

void sw_start(const SwInstance* self, mjtNum* plugin_state, int lead) {
  const SwBinding* b = &self->binding;
  if (!self->configured) return;
  if (b->torque_drive) {
    // SpeedController.for_vehicle: the integral that gives the holding force at zero error, and its command.
    if (lead) plugin_state[SW_STATE_INTEGRAL] = self->holding_force / b->integral_gain;
    double command = b->integral_gain * (self->holding_force / b->integral_gain) / (double)b->all_wheels;
    command = command < -b->force_limit_n ? -b->force_limit_n : command > b->force_limit_n ? b->force_limit_n : command;
    for (int64_t w = 0; w < b->wheels; w++) plugin_state[SW_STATE_COMMAND + w] = command;
  }
  if (b->rut_nodes == 0 || !(self->run_in_sinkage > 0)) return;
  // RutMemory.commit from the track's start to x = 0: the nodes after the first, up to x = 0.
  int64_t last = (int64_t)floor((0.0 - b->rut_start) / b->rut_spacing);
  if (last > b->rut_nodes - 1) last = b->rut_nodes - 1;
  mjtNum* ruts = plugin_state + SW_STATE_SIZE;
  for (int64_t w = 0; w < b->wheels; w++) {  // the rut itself, then what each wheel behind the first meets
    for (int64_t k = 1; k <= last; k++) ruts[w * b->rut_nodes + k] = self->run_in_sinkage;
  }
}
