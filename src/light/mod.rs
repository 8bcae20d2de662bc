//! Light sources: emissive triangles, point and spot lights, and the light set chosen by power.
