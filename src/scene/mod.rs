//! Scenes: what the renderer sees (geometry in Embree, materials, lights, camera).

pub mod load;
