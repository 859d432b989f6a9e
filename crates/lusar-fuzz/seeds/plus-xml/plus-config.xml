<?xml version="1.0" encoding="utf-8"?>
<PlusConfiguration version="2.1">
  <DataCollection StartupDelaySec="1.0">
    <DeviceSet Name="lusar virtual lab: stereo-tracked LUS probe over a triple N-wire phantom" Description="Written by lusar-sim" />
  </DataCollection>
  <CoordinateDefinitions>
    <Transform From="Phantom" To="Reference" Matrix="1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1" />
  </CoordinateDefinitions>
  <Segmentation
    ApproximateSpacingMmPerPixel="0.1"
    MorphologicalOpeningCircleRadiusMm="0.2"
    MorphologicalOpeningBarSizeMm="1.0"
    ClipRectangleOrigin="0 0"
    ClipRectangleSize="280 200"
    MaxLinePairDistanceErrorPercent="10.0"
    AngleToleranceDegrees="10.0"
    MaxAngleDifferenceDegrees="10.0"
    MinThetaDegrees="-70.0"
    MaxThetaDegrees="70.0"
    MaxLineShiftMm="10.0"
    ThresholdImagePercent="40.0"
    CollinearPointsMaxDistanceFromLineMm="0.6"
    UseOriginalImageIntensityForDotIntensityScore="FALSE"
    NumberOfMaximumFiducialPointCandidates="30" />
  <PhantomDefinition>
    <Description Name="lusar virtual lab triple N-wire phantom" Type="Multi-N" Version="1.0" WiringVersion="1.0" Institution="lusar-sim" />
    <Geometry>
      <Pattern Type="NWire">
        <Wire Name="1:F46.0_B46.0_Z5.0" EndPointFront="46.0 0.0 5.0" EndPointBack="46.0 60.0 5.0" />
        <Wire Name="2:F35.5_B44.5_Z5.0" EndPointFront="35.5 0.0 5.0" EndPointBack="44.5 60.0 5.0" />
        <Wire Name="3:F34.0_B34.0_Z5.0" EndPointFront="34.0 0.0 5.0" EndPointBack="34.0 60.0 5.0" />
      </Pattern>
      <Pattern Type="NWire">
        <Wire Name="4:F46.0_B46.0_Z10.0" EndPointFront="46.0 0.0 10.0" EndPointBack="46.0 60.0 10.0" />
        <Wire Name="5:F44.5_B35.5_Z10.0" EndPointFront="44.5 0.0 10.0" EndPointBack="35.5 60.0 10.0" />
        <Wire Name="6:F34.0_B34.0_Z10.0" EndPointFront="34.0 0.0 10.0" EndPointBack="34.0 60.0 10.0" />
      </Pattern>
      <Pattern Type="NWire">
        <Wire Name="7:F46.0_B46.0_Z15.0" EndPointFront="46.0 0.0 15.0" EndPointBack="46.0 60.0 15.0" />
        <Wire Name="8:F35.5_B44.5_Z15.0" EndPointFront="35.5 0.0 15.0" EndPointBack="44.5 60.0 15.0" />
        <Wire Name="9:F34.0_B34.0_Z15.0" EndPointFront="34.0 0.0 15.0" EndPointBack="34.0 60.0 15.0" />
      </Pattern>
      <Landmarks>
        <Landmark Name="F1" Position="0.0 0.0 0.0" />
        <Landmark Name="F2" Position="80.0 0.0 0.0" />
        <Landmark Name="F3" Position="65.0 60.0 0.0" />
        <Landmark Name="F4" Position="0.0 45.0 -10.0" />
      </Landmarks>
    </Geometry>
  </PhantomDefinition>
</PlusConfiguration>
