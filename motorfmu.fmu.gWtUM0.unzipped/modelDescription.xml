<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" generationDateAndTime="2026-12-17T18:05:40Z" generationTool="CasADi" instantiationToken="51f4f3787e23c00d1128facc6cc2738c" modelName="motorfmu" variableNamingConvention="structured">
    <ModelExchange modelIdentifier="motorfmu" providesAdjointDerivatives="true" providesDirectionalDerivatives="true"/>
    <ModelVariables>
        <Float64 causality="independent" name="time" valueReference="4294967295"/>
        <Float64 causality="input" name="v" start="0" valueReference="1"/>
        <Float64 causality="output" initial="calculated" name="theta" valueReference="2"/>
        <Float64 causality="output" initial="calculated" name="omega" valueReference="3"/>
        <Float64 derivative="2" name="der(theta)" valueReference="4"/>
        <Float64 initial="calculated" name="__assign__der(theta)__" valueReference="5"/>
        <Float64 derivative="3" name="der(omega)" valueReference="6"/>
        <Float64 initial="calculated" name="__assign__der(omega)__" valueReference="7"/>
    </ModelVariables>
    <ModelStructure>
        <Output dependencies="2" valueReference="2"/>
        <Output dependencies="3" valueReference="3"/>
        <ContinuousStateDerivative dependencies="3" valueReference="4"/>
        <ContinuousStateDerivative dependencies="3 1" valueReference="6"/>
        <InitialUnknown dependencies="2" valueReference="2"/>
        <InitialUnknown dependencies="3" valueReference="3"/>
        <InitialUnknown dependencies="3" valueReference="4"/>
        <InitialUnknown dependencies="3 1" valueReference="6"/>
    </ModelStructure>
</fmiModelDescription>
