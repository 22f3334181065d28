<!-- Placeholder file: tests/runtime only check that lab.cyclonedds_profile must exist. -->
<CycloneDDS/>
