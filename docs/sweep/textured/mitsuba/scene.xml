<?xml version="1.0" encoding="utf-8"?>
<!-- Exported by lightbake 0.1.0 -->
<scene version="3.0.0">
  <integrator type="path"><integer name="max_depth" value="-1"/></integrator>
  <sensor type="perspective">
    <string name="fov_axis" value="y"/>
    <float name="fov" value="55.0000000"/>
    <float name="near_clip" value="0.01"/>
    <transform name="to_world"><matrix value="-1.000000000 0.000000000 0.000000000 0.000000000 0.000000000 0.988116443 -0.153707013 1.500000000 0.000000000 -0.153707013 -0.988116443 3.500000000 0.000000000 0.000000000 0.000000000 1.000000000"/></transform>
    <sampler type="independent"><integer name="sample_count" value="1024"/></sampler>
    <film type="hdrfilm"><integer name="width" value="128"/><integer name="height" value="128"/><string name="pixel_format" value="rgb"/><rfilter type="box"/></film>
  </sensor>
  <bsdf id="mat0" type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="textures/tex0.png"/><string name="filter_type" value="bilinear"/></texture></bsdf>
  <bsdf id="mat1" type="normalmap"><texture type="bitmap" name="normalmap"><boolean name="raw" value="true"/><string name="filename" value="textures/normal1.png"/></texture><bsdf type="diffuse"><rgb name="reflectance" value="0.8000000, 0.7800000, 0.7500000"/></bsdf></bsdf>
  <bsdf id="mat2" type="diffuse"><rgb name="reflectance" value="1.0000000, 1.0000000, 1.0000000"/></bsdf>
  <shape type="ply"><string name="filename" value="meshes/instance0.ply"/><ref id="mat0"/></shape>
  <shape type="ply"><string name="filename" value="meshes/instance1.ply"/><ref id="mat1"/></shape>
  <emitter type="spot"><transform name="to_world"><lookat origin="-1.8, 2.4, -1.7" target="-0.9432941, 1.8859766, -1.7428352" up="0, 1, 0"/></transform><rgb name="intensity" value="20.0000000, 18.0000000, 16.0000000"/><float name="cutoff_angle" value="45.836624"/><float name="beam_width" value="43.544792"/></emitter>
  <emitter type="constant"><rgb name="radiance" value="0.1000000, 0.1000000, 0.1000000"/></emitter>
</scene>
