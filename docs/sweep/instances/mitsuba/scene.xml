<?xml version="1.0" encoding="utf-8"?>
<!-- Exported by lightbake 0.1.0 -->
<scene version="3.0.0">
  <integrator type="path"><integer name="max_depth" value="-1"/></integrator>
  <sensor type="perspective">
    <string name="fov_axis" value="y"/>
    <float name="fov" value="50.0000000"/>
    <float name="near_clip" value="0.01"/>
    <transform name="to_world"><matrix value="-1.000000000 0.000000000 0.000000000 0.000000000 0.000000000 0.871575534 -0.490261286 9.000000000 0.000000000 -0.490261286 -0.871575534 16.000000000 0.000000000 0.000000000 0.000000000 1.000000000"/></transform>
    <sampler type="independent"><integer name="sample_count" value="1024"/></sampler>
    <film type="hdrfilm"><integer name="width" value="128"/><integer name="height" value="128"/><string name="pixel_format" value="rgb"/><rfilter type="box"/></film>
  </sensor>
  <bsdf id="mat0" type="diffuse"><rgb name="reflectance" value="0.5000000, 0.5000000, 0.5000000"/></bsdf>
  <bsdf id="mat1" type="diffuse"><rgb name="reflectance" value="0.6000000, 0.4500000, 0.2500000"/></bsdf>
  <bsdf id="mat2" type="diffuse"><rgb name="reflectance" value="0.6500000, 0.6500000, 0.6500000"/></bsdf>
  <bsdf id="mat3" type="diffuse"><rgb name="reflectance" value="1.0000000, 1.0000000, 1.0000000"/></bsdf>
  <shape type="ply"><string name="filename" value="meshes/instance0.ply"/><ref id="mat0"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance1.ply"/><ref id="mat1"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance2.ply"/><ref id="mat2"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance3.ply"/><ref id="mat1"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance4.ply"/><ref id="mat2"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance5.ply"/><ref id="mat1"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance6.ply"/><ref id="mat2"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance7.ply"/><ref id="mat1"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance8.ply"/><ref id="mat2"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance9.ply"/><ref id="mat1"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance10.ply"/><ref id="mat2"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance11.ply"/><ref id="mat1"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance12.ply"/><ref id="mat2"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance13.ply"/><ref id="mat1"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance14.ply"/><ref id="mat2"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance15.ply"/><ref id="mat1"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance16.ply"/><ref id="mat2"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance17.ply"/><ref id="mat1"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance18.ply"/><ref id="mat2"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance19.ply"/><ref id="mat1"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance20.ply"/><ref id="mat2"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance21.ply"/><ref id="mat1"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance22.ply"/><ref id="mat2"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance23.ply"/><ref id="mat1"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance24.ply"/><ref id="mat2"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance25.ply"/><ref id="mat1"/></shape>
  <emitter type="directional"><vector name="direction" x="0.35777095" y="-0.89442724" z="0.26832828"/><rgb name="irradiance" value="5.0000000, 5.0000000, 5.0000000"/></emitter>
  <emitter type="constant"><rgb name="radiance" value="0.3000000, 0.4500000, 0.7000000"/></emitter>
</scene>
