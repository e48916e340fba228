//! The library's integration tests, one binary (linked once): each module is one
//! subject, named as before. Three tests stay binaries of their own because they
//! change process-wide state: `steady_state` (a counting global allocator),
//! `simd_paths` and `quad_pairs` (the SIMD level).

#[path = "../common/mod.rs"]
mod common;

mod deferred;
mod derivatives;
mod determinism;
mod fill_rule;
mod frame_api;
mod glint_inspect;
mod glint_kernels_exact;
mod glint_normal_map;
mod glint_scenes;
mod glints_db23;
mod glints_db23_oracle;
mod glints_elongated;
mod glints_filtered;
mod glints_zk16;
mod glints_zk16_oracle;
mod golden_scenes;
mod hostile_input;
mod hostile_props;
mod inspect_specular;
mod inspect_tile;
mod module_graph;
mod normal_map;
mod scene_errors;
mod scene_load;
mod scene_mesh;
mod scene_robust;
mod shader_materials;
mod specular_aa_filters;
mod specular_scene;
mod specular_shader;
mod texture_lod;
mod view_switch;
