<?xml version="1.0" encoding="utf-8"?>
<!-- Exported by lightbake 0.1.0 -->
<scene version="3.0.0">
  <integrator type="path"><integer name="max_depth" value="-1"/></integrator>
  <sensor type="perspective">
    <string name="fov_axis" value="y"/>
    <float name="fov" value="60.0000038"/>
    <float name="near_clip" value="0.01"/>
    <transform name="to_world"><matrix value="-0.731893897 0.118546486 0.671027660 0.300000012 0.000000004 0.984750926 -0.173970133 1.600000024 -0.681418657 -0.127327681 -0.720733225 4.699999809 0.000000000 0.000000000 0.000000000 1.000000000"/></transform>
    <sampler type="independent"><integer name="sample_count" value="1024"/></sampler>
    <film type="hdrfilm"><integer name="width" value="128"/><integer name="height" value="128"/><string name="pixel_format" value="rgb"/><rfilter type="box"/></film>
  </sensor>
  <bsdf id="mat0" type="diffuse"><rgb name="reflectance" value="0.7000000, 0.7000000, 0.7000000"/></bsdf>
  <bsdf id="mat1" type="diffuse"><rgb name="reflectance" value="0.4500000, 0.3000000, 0.1800000"/></bsdf>
  <bsdf id="mat2" type="diffuse"><rgb name="reflectance" value="0.2000000, 0.3000000, 0.5000000"/></bsdf>
  <bsdf id="mat3" type="diffuse"><rgb name="reflectance" value="1.0000000, 1.0000000, 1.0000000"/></bsdf>
  <shape type="ply"><string name="filename" value="meshes/instance0.ply"/><ref id="mat0"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance1.ply"/><ref id="mat1"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance2.ply"/><ref id="mat2"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance3.ply"/><ref id="mat0"/></shape>
  <emitter type="directional"><vector name="direction" x="-0.8384435" y="-0.5030662" z="0.20961109"/><rgb name="irradiance" value="4.0000000, 3.8000000, 3.4000001"/></emitter>
  <emitter type="constant"><rgb name="radiance" value="0.2000000, 0.3000000, 0.5000000"/></emitter>
</scene>
