<!-- IL2CPP stripping: keep Courtside's assemblies whole (their decoded message classes are only touched through
     fields, which high stripping levels can trim). Unity does not read link.xml files inside UPM packages: the
     editor script Editor/LinkXmlProvider.cs hands this file to the linker on every build (or copy it into Assets/).
     No Google.Protobuf here: see Documentation~/index.md. -->
<linker>
  <assembly fullname="Courtside.Core" preserve="all" />
  <assembly fullname="Courtside.Runtime" preserve="all" />
  <!-- ClientWebSocket lives in System; keep its WebSocket types for IL2CPP on UWP and Android -->
  <assembly fullname="System">
    <namespace fullname="System.Net.WebSockets" preserve="all" />
  </assembly>
</linker>
