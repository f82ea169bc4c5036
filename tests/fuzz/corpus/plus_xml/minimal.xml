<PlusConfiguration version="2.1">
 <CoordinateDefinitions>
  <Transform From="Image" To="Probe" Matrix="1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1"/>
 </CoordinateDefinitions>
 <VolumeReconstruction OutputSpacing="0.5 0.5 0.5" ClipRectangleOrigin="0 0" ClipRectangleSize="10 10"/>
</PlusConfiguration>
