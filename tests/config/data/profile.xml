<!-- Fixture: the runtime tests only check that lab.cyclonedds_profile names a file that exists. -->
<CycloneDDS/>
