// The Wong snow contact plugin's shared declarations: the binding an instance reads, its plugin state, and
// the MJCF configuration (config.c) with which an instance binds itself.

#ifndef SNOWCONTACT_WONG_H_
#define SNOWCONTACT_WONG_H_

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>

#define SW_MAX_WHEELS 4
#define SW_MAX_CHAIN 8
#define SW_SURFACE_BLOCK 16
#define SW_PAIRWISE_BLOCK 128
#define SW_MAX_STRIPS 128  // plugin.MAX_STRIPS: a snow field's strips under one track
#define SW_RAY_CLEARANCE_M 1e-9
#define SW_OUTPUTS 8
#define SW_SCRATCH_PER_RAY 7  // plugin.SCRATCH_PER_RAY: wong.c's law
#define SW_LINEAR_REACH_M 0.05  // contact.LINEAR_REACH_M
#define SW_LINEAR_STAGES 4      // contact.LINEAR_STAGES
#define SW_LINEAR_SPAN_STEPS 2  // contact.LINEAR_SPAN_STEPS
#define SW_LINEAR_SPAN_TOLERANCE 3e-5       // contact.LINEAR_SPAN_TOLERANCE
#define SW_LINEAR_SPAN_FORCE_FLOOR_N 1000.0  // contact.LINEAR_SPAN_FORCE_FLOOR_N
#define SW_STRIP_LOOKAHEAD_NODES 2  // contact.STRIP_LOOKAHEAD_NODES

// The base the radial tyre's stages linearise about (contact.WongContact.stage_forces): per wheel its centre,
// the rays' resultant and its Jacobian d(fx, fz)/d(x, z), the deepest loaded column, the loaded area, and where
// the compaction resistance was read (the leading loaded column, or the centre).
enum { SW_BASE_X, SW_BASE_Z, SW_BASE_FX, SW_BASE_FZ, SW_BASE_FX_X, SW_BASE_FX_Z, SW_BASE_FZ_X, SW_BASE_FZ_Z,
       SW_BASE_SINKAGE, SW_BASE_AREA, SW_BASE_READ_X, SW_BASE_VALUES };

// Plugin state of one instance (mjtNum entries).
enum {
  SW_STATE_OUTPUT = 0,                                         // SW_OUTPUTS x SW_MAX_WHEELS, output-major
  SW_STATE_COMMAND = SW_STATE_OUTPUT + SW_OUTPUTS * SW_MAX_WHEELS,  // each wheel's traction command, N
  SW_STATE_PREVIOUS_X = SW_STATE_COMMAND + SW_MAX_WHEELS,       // each wheel's x at the last state, m
  SW_STATE_PREVIOUS_SINKAGE = SW_STATE_PREVIOUS_X + SW_MAX_WHEELS,  // and its sinkage there, m
  SW_STATE_HAS_PREVIOUS = SW_STATE_PREVIOUS_SINKAGE + SW_MAX_WHEELS,
  SW_STATE_INTEGRAL,                                           // the speed controller's integral, m
  SW_STATE_HAS_BASE,   // 1: the base holds a full evaluation of the radial tyre
  SW_STATE_BASE_USES,  // the stages linearised about it since it was taken
  SW_STATE_BASE,      // SW_BASE_VALUES x SW_MAX_WHEELS, value-major
  SW_STATE_PREVIOUS_Z = SW_STATE_BASE + SW_BASE_VALUES * SW_MAX_WHEELS,  // each wheel's z at the last state, m
  SW_STATE_PREVIOUS_TIME = SW_STATE_PREVIOUS_Z + SW_MAX_WHEELS,          // the last state's time, s
  // Per wheel, the rut under it that advance's evaluation at the last state saw, m (NaN: its forces are not to be
  // taken again: the radial tyre, torque drive, or outputs kept by another path).
  SW_STATE_KEPT_RUT,
  // 1 where the drive gave all it could over the step that reached this state (in the instance holding the
  // integral): a traction short of its command, or a command at the driveline's largest.
  SW_STATE_DRIVE_AT_LIMIT = SW_STATE_KEPT_RUT + SW_MAX_WHEELS,
  SW_STATE_BASE_SPAN,  // the steps whose stages the base serves: 1, or SW_LINEAR_SPAN_STEPS once extended
  SW_STATE_SPAN_FITS,  // 1: the last base's prediction at the step end that replaced it was within tolerance
  SW_STATE_SIZE
};

// Outputs per wheel, in the order of `WheelForces` (fx, fz, normal force, sinkage, resistance, traction, and the
// wheel's shares of the belly's support and drag).
enum { SW_FX, SW_FZ, SW_NORMAL, SW_SINKAGE, SW_RESISTANCE, SW_TRACTION, SW_BELLY_LOAD, SW_BELLY_DRAG };

typedef struct {
  int64_t bound;    // 0: the instance adds no force and keeps no state
  int64_t commits;  // advance records, presses the ruts and drives (0: the ruts are only read)
  int64_t wheels;
  int64_t wheel_body[SW_MAX_WHEELS];
  int64_t chain_length[SW_MAX_WHEELS];
  int64_t chain_dof[SW_MAX_WHEELS][SW_MAX_CHAIN];
  int64_t chain_joint[SW_MAX_WHEELS][SW_MAX_CHAIN];
  int64_t chain_type[SW_MAX_WHEELS][SW_MAX_CHAIN];

  // The track sampled at `samples` points (TrackWindow), and the highest surface of each SW_SURFACE_BLOCK.
  int64_t samples;
  const double* surface_x;
  const double* surface_z;
  const double* surface_slope;
  const double* strength;
  const double* max_sinkage;
  const double* kappa;
  const double* log_kappa_max_sinkage;
  const double* snow_top;
  const double* block_top;

  // The tyre.
  int64_t radial;
  int64_t normal_force;
  int64_t torque_drive;
  int64_t unilateral;
  int64_t rays;
  const double* ray_sin;
  const double* ray_cos;
  const double* ray_stiffness;
  const double* ray_area;
  double tire_stiffness;
  double radius;
  double contact_area;
  double tire_width;

  // The laws' constants (snowcontact.params, snowcontact.tire).
  double min_incidence;
  double rolling_coefficient;
  double cohesion_pa;
  double tan_friction;
  double bare_friction;

  // The belly (body -1: none).
  int64_t belly_body;
  double belly_offset[3];
  double belly_width;

  // Ruts on one node layout: the track's, the one each wheel meets; on a snow field its strips under the track.
  int64_t rut_nodes;  // 0: elastic snow
  int64_t rut_first;
  double rut_start;
  double rut_spacing;
  double* rut;
  double* met_rut[SW_MAX_WHEELS];
  int64_t field_strips;
  double* field_rows;         // field_strips x rut_nodes
  const double* field_caps;   // field_strips x rut_nodes

  // This mjData's own buffers.
  double* scratch;  // SW_SCRATCH_PER_RAY x rays: each ray's fx, fz, loaded area, d fz / d(x, z), d fx / d(x, z)
  double* output;   // SW_OUTPUTS x wheels, then column x and column sinkage (wheels x rays each)

  // The speed controller (drive.pi_step), run by the last instance for every track's wheels.
  int64_t travel_dof;
  int64_t all_wheels;
  double target_mps;
  double proportional;
  double integral_gain;
  double force_limit_n;

  int64_t linear_stages;  // the radial tyre's stages are linearised about the step's start (0: each in full)
  int64_t square_root_rays;      // the rays' law: 1 square-root (tire.RAY_LAWS), 0 linear
  double ray_onset_compression;  // c0 of the square-root law, m (tire.RAY_ONSET_COMPRESSION_M)
  double belly_area;             // the model's share of the belly's area on the snow, m^2
  double belly_max_pressure_per_strength;  // params.BELLY_MAX_PRESSURE_PER_STRENGTH
  // A wheel's resistance in the rut of the wheels ahead (snow.trailing_resistance_n): each wheel's coefficient,
  // the depth of the depth ratio, and the strength of snow at its final density (C_r rho_f), Pa.
  double trailing_coefficient[SW_MAX_WHEELS];
  double trailing_depth_scale;
  double final_strength;
  // Bulldozing (snow.bulldozing_resistance_n): b z (cohesive + weight_per_m P_w z) for z of snow pushed ahead.
  double bulldozing_cohesive_pa;
  double bulldozing_weight_per_m;
  // 1: every evaluation writes every output (BoundContact.record reads them after mj_forward); 0: once a state
  // is kept, a step's stages without torque drive, whose forces the resistance does not push, leave it out
  // (written as 0, with the traction and the belly's shares).
  int64_t full_outputs;
  // The radial tyre's rays the last full evaluation of each wheel wrote, [first, end): those at either end of the
  // fan clear of the highest surface within reach are left out, their columns as they were (wong.c's law).
  int64_t rays_first[SW_MAX_WHEELS];
  int64_t rays_end[SW_MAX_WHEELS];
} SwBinding;

// The bodies from the world down to a binding's wheels and belly body, each after its parent (wong.c's place):
// advance places them from qpos alone. Built for one model and binding; `placed` 0 where it cannot place them.
#define SW_MAX_FRAMES 32
typedef struct {
  const mjModel* model;
  int64_t wheels, wheel_body[SW_MAX_WHEELS], belly_body;  // what it was built for (belly_body -1: not placed)
  int placed, count;
  int body[SW_MAX_FRAMES], parent[SW_MAX_FRAMES], oriented[SW_MAX_FRAMES];  // parent: index in the plan, -1 world
  int wheel_frame[SW_MAX_WHEELS], belly_frame;
} SwPlan;

// An instance's own data (d->plugin_data): the binding first, which snowcontact's Python side may overwrite
// (multibody/plugin.py), then what an instance configured from MJCF owns.
typedef struct {
  SwBinding binding;
  int configured;    // its <config> names its wheels: it binds itself (config.c)
  const mjModel* model;  // the model it was configured from, and its plugin state's size there
  int state_size;
  int reconfigure;       // its configuration from the model it was stepped with failed: tried again at each use
  int instance;      // its plugin instance
  int sampled;       // the track's samples are taken (at the first evaluation: they need the geoms' poses)
  double track_y;    // where the track runs across the ground, m
  double run_in_sinkage;  // the front wheel's rut behind x = 0 at reset, m
  double holding_force;   // the drive force, all wheels, that holds the speed at reset, N
  double ground_top;  // the rays that find the ground start here, m
  int snow_geom;      // the world geom whose top is the virgin snow surface, or -1: snow_depth_m everywhere
  double snow_depth, density, final_density, strength_per_gcc;  // the snow's keys
  double* owned;     // one allocation for every array of a configured instance
  // The ground along the track from terrain_file (terrain_points 0: the scene's geoms): rows of x, ground and
  // (with terrain_depth) the snow's depth.
  int64_t terrain_points;
  int terrain_depth;
  double* terrain;
  SwPlan plan;  // zeroed: built at the first advance
  int warned_off_track;  // a wheel has left the track since the run began, and advance has said so
} SwInstance;

// An instance's name in messages ("(unnamed)" for an instance without one).
const char* sw_instance_name(const mjModel* m, int instance);

// The config keys (attributes) of snowcontact.wong into `names` (room for `room`); their count.
int sw_config_names(const char** names, int room);

// The plugin state an instance needs: SW_STATE_SIZE, plus the ruts of a configured instance on plastic snow.
// On a config error: -1 and a one-line message in `error`.
int sw_state_size(const mjModel* m, int instance, char* error, int error_size);

// Configure an instance from its <config> into `self` (allocated, zeroed by the caller), its ruts in `state`, the
// instance's plugin state. 0, or -1 with a one-line message in `error`.
int sw_configure(const mjModel* m, mjtNum* state, int instance, SwInstance* self, char* error, int error_size);

// Take the track's samples of a configured instance: the scene's ground under the track (its world geoms
// that collide), with the snow on it. 0, or -1 with a message in `error`.
int sw_sample_track(const mjModel* m, const mjData* d, SwInstance* self, char* error, int error_size);

// A configured instance's plugin state at reset: the speed controller holding the speed (its integral in the
// `lead` instance), and the front wheel's rut behind x = 0 (a vehicle that arrived rolling in its own track).
void sw_start(const SwInstance* self, mjtNum* plugin_state, int lead);

// The highest surface of each SW_SURFACE_BLOCK samples.
void sw_block_tops(const double* surface, int64_t samples, double* tops);

#endif  // SNOWCONTACT_WONG_H_
