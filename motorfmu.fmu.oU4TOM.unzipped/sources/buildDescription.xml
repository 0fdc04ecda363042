<?xml version="1.0" encoding="UTF-8"?>
<fmiBuildDescription fmiVersion="3.0">
    <BuildConfiguration modelIdentifier="motorfmu">
        <SourceFileSet>
            <SourceFile name="motorfmu.c"/>
            <SourceFile name="motorfmu.h"/>
            <SourceFile name="motorfmu_wrap.c"/>
        </SourceFileSet>
    </BuildConfiguration>
</fmiBuildDescription>
