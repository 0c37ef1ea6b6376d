<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="NullFmu" guid="{6e756c6c-666d-7500-0000-000000000001}"
  description="Does nothing: the importer-overhead baseline of bench/run_bench.py" generationTool="bench/nullfmu (hand-written)"
  variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="NullFmu" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUstate="false"
    canSerializeFMUstate="false" providesDirectionalDerivative="false"/>
  <DefaultExperiment startTime="0" stopTime="0.36" stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="phi[1]" valueReference="0" causality="output" variability="continuous" initial="exact" description="copy of the last value set (nothing is computed)"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="phi[2]" valueReference="1" causality="output" variability="continuous" initial="exact" description="copy of the last value set (nothing is computed)"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="phi[3]" valueReference="2" causality="output" variability="continuous" initial="exact" description="copy of the last value set (nothing is computed)"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="phi[4]" valueReference="3" causality="output" variability="continuous" initial="exact" description="copy of the last value set (nothing is computed)"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="phi[5]" valueReference="4" causality="output" variability="continuous" initial="exact" description="copy of the last value set (nothing is computed)"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="dphi[1]" valueReference="5" causality="output" variability="continuous" initial="exact" description="copy of the last value set (nothing is computed)"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="dphi[2]" valueReference="6" causality="output" variability="continuous" initial="exact" description="copy of the last value set (nothing is computed)"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="dphi[3]" valueReference="7" causality="output" variability="continuous" initial="exact" description="copy of the last value set (nothing is computed)"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="dphi[4]" valueReference="8" causality="output" variability="continuous" initial="exact" description="copy of the last value set (nothing is computed)"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="dphi[5]" valueReference="9" causality="output" variability="continuous" initial="exact" description="copy of the last value set (nothing is computed)"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="tau[1]" valueReference="10" causality="input" variability="continuous" description="ignored"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="tau[2]" valueReference="11" causality="input" variability="continuous" description="ignored"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="tau[3]" valueReference="12" causality="input" variability="continuous" description="ignored"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="tau[4]" valueReference="13" causality="input" variability="continuous" description="ignored"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="tau[5]" valueReference="14" causality="input" variability="continuous" description="ignored"><Real start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies=""/>
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies=""/>
      <Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies=""/>
      <Unknown index="7" dependencies=""/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="9" dependencies=""/>
      <Unknown index="10" dependencies=""/>
    </Outputs>
  </ModelStructure>
</fmiModelDescription>
