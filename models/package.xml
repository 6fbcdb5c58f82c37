<?xml version="1.0"?>
<!-- Lets Drake resolve package://drake_duallqr_models/... URIs (PackageMap.AddPackageXml). -->
<package format="2">
  <name>drake_duallqr_models</name>
  <version>0.1.0</version>
  <description>Hand-written models for drake_duallqr: UR5e with a suction cup, apple pendulum.</description>
  <maintainer email="noreply@example.com">drake_duallqr</maintainer>
  <license>BSD-3-Clause</license>
</package>
