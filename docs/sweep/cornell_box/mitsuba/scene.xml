<?xml version="1.0" encoding="utf-8"?>
<!-- Exported by lightbake 0.1.0 -->
<scene version="3.0.0">
  <integrator type="path"><integer name="max_depth" value="-1"/></integrator>
  <sensor type="perspective">
    <string name="fov_axis" value="y"/>
    <float name="fov" value="39.3077011"/>
    <float name="near_clip" value="0.01"/>
    <transform name="to_world"><matrix value="1.000000000 0.000000000 0.000000000 0.278000027 0.000000000 1.000000000 0.000000000 0.273000002 0.000000000 0.000000000 1.000000000 -0.800000012 0.000000000 0.000000000 0.000000000 1.000000000"/></transform>
    <sampler type="independent"><integer name="sample_count" value="1024"/></sampler>
    <film type="hdrfilm"><integer name="width" value="128"/><integer name="height" value="128"/><string name="pixel_format" value="rgb"/><rfilter type="box"/></film>
  </sensor>
  <bsdf id="mat0" type="diffuse"><rgb name="reflectance" value="0.7250000, 0.7100000, 0.6800000"/></bsdf>
  <bsdf id="mat1" type="diffuse"><rgb name="reflectance" value="0.6300000, 0.0650000, 0.0500000"/></bsdf>
  <bsdf id="mat2" type="diffuse"><rgb name="reflectance" value="0.1400000, 0.4500000, 0.0910000"/></bsdf>
  <bsdf id="mat3" type="diffuse"><rgb name="reflectance" value="0.7800000, 0.7800000, 0.7800000"/></bsdf>
  <bsdf id="mat4" type="diffuse"><rgb name="reflectance" value="1.0000000, 1.0000000, 1.0000000"/></bsdf>
  <shape type="ply"><string name="filename" value="meshes/instance0.ply"/><ref id="mat0"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance1.ply"/><ref id="mat1"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance2.ply"/><ref id="mat2"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance3.ply"/><ref id="mat3"/><emitter type="area"><rgb name="radiance" value="17.0000000, 12.0000000, 4.0000000"/></emitter></shape>
  <shape type="ply"><string name="filename" value="meshes/instance4.ply"/><ref id="mat0"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance5.ply"/><ref id="mat0"/></shape>
</scene>
